//! Layer 4 (robot). Limb kinematics in the trunk frame.
//!
//! * [`limb_forward`] — joint origins, axes and body CoMs, and the contact point, for joint
//!   positions `q`, into a stack-allocated [`LimbState`];
//! * [`LimbState::column`] — the translational contact Jacobian: column `k` is
//!   `a_k × (p − o_k)` (revolute) or `a_k` (prismatic);
//! * [`LimbState::gravity_torques`] — `g_k = −Σ_{bodies b below k} m_b γ·(a_k × (c_b − o_k))`
//!   for gravity `γ` in the trunk frame: the torques that hold the limb's own weight (SPEC §1,
//!   Eq. 4-16), Pinocchio's generalised gravity restricted to the limb;
//! * [`whole_body_com`] — mass and CoM of a configuration;
//! * [`limb_ik`] — damped Newton on the contact point, from the default pose, projected onto
//!   the joint limits when the free solution violates them. Unreachable targets and limit
//!   violations are statuses. [`limb_ik_from`] starts from a nearby solution, but for
//!   redundant limbs, whose solution would then depend on the path.

use super::model::{JointKind, LimbModel, RobotModel, MAX_LIMB_JOINTS};
use crate::math::Vec3;
use nalgebra::{
    DMatrix, DVector, Isometry3, Matrix3, Point3, Translation3, Unit, UnitQuaternion, Vector3,
};

/// Per-limb scratch of [`limb_forward`]: everything in the trunk frame.
#[derive(Clone, Debug)]
pub struct LimbState {
    pub n: usize,
    pub origin: [Vector3<f64>; MAX_LIMB_JOINTS],
    pub axis: [Vector3<f64>; MAX_LIMB_JOINTS],
    /// CoM of the body moved by joint k.
    pub com: [Vector3<f64>; MAX_LIMB_JOINTS],
    pub prismatic: [bool; MAX_LIMB_JOINTS],
    pub foot: Vector3<f64>,
}

impl Default for LimbState {
    fn default() -> Self {
        LimbState {
            n: 0,
            origin: [Vector3::zeros(); MAX_LIMB_JOINTS],
            axis: [Vector3::zeros(); MAX_LIMB_JOINTS],
            com: [Vector3::zeros(); MAX_LIMB_JOINTS],
            prismatic: [false; MAX_LIMB_JOINTS],
            foot: Vector3::zeros(),
        }
    }
}

/// Forward kinematics of one limb at `q` (chain order).
pub fn limb_forward(limb: &LimbModel, q: &[f64], st: &mut LimbState) {
    let mut t = Isometry3::identity();
    st.n = limb.joints.len();
    for (k, j) in limb.joints.iter().enumerate() {
        t *= j.placement;
        st.origin[k] = t.translation.vector;
        st.axis[k] = t.rotation * j.axis;
        st.prismatic[k] = j.kind == JointKind::Prismatic;
        t *= match j.kind {
            // The axis is a unit vector (the model builder normalises it).
            JointKind::Revolute => Isometry3::from_parts(
                Translation3::identity(),
                UnitQuaternion::from_axis_angle(&Unit::new_unchecked(j.axis), q[k]),
            ),
            JointKind::Prismatic => {
                Isometry3::translation(j.axis.x * q[k], j.axis.y * q[k], j.axis.z * q[k])
            }
        };
        st.com[k] = (t * Point3::from(j.com)).coords;
    }
    st.foot = (t * Point3::from(limb.foot)).coords;
}

impl LimbState {
    /// Column `k` of the contact Jacobian.
    #[inline]
    pub fn column(&self, k: usize) -> Vector3<f64> {
        if self.prismatic[k] {
            self.axis[k]
        } else {
            self.axis[k].cross(&(self.foot - self.origin[k]))
        }
    }

    /// Gravity torques for gravity `g` (trunk frame) into `out[..n]`.
    pub fn gravity_torques(&self, limb: &LimbModel, g: &Vector3<f64>, out: &mut [f64]) {
        for k in 0..self.n {
            let mut tau = 0.0;
            for b in k..self.n {
                let m = limb.joints[b].mass;
                if m == 0.0 {
                    continue;
                }
                let lever = if self.prismatic[k] {
                    self.axis[k]
                } else {
                    self.axis[k].cross(&(self.com[b] - self.origin[k]))
                };
                tau -= m * g.dot(&lever);
            }
            out[k] = tau;
        }
    }
}

/// Contact point, Jacobian columns and gravity torques of a limb: plain output values.
#[derive(Clone, Debug, PartialEq)]
pub struct LimbKinematics {
    pub foot: Vec3,
    /// Columns of the 3 × n Jacobian.
    pub columns: Vec<Vec3>,
    pub gravity_torque: Vec<f64>,
}

/// [`limb_forward`] plus Jacobian and gravity torques, as values.
pub fn limb_kinematics(limb: &LimbModel, q: &[f64], g: &Vector3<f64>) -> LimbKinematics {
    let mut st = LimbState::default();
    limb_forward(limb, q, &mut st);
    let mut gt = vec![0.0; st.n];
    st.gravity_torques(limb, g, &mut gt);
    LimbKinematics {
        foot: [st.foot.x, st.foot.y, st.foot.z],
        columns: (0..st.n)
            .map(|k| {
                let c = st.column(k);
                [c.x, c.y, c.z]
            })
            .collect(),
        gravity_torque: gt,
    }
}

/// Total mass and CoM (trunk frame) with limb `i` at `qs[i]`, plus point masses
/// `(mass, position in the trunk frame)`.
pub fn whole_body_com(
    model: &RobotModel,
    qs: &[Vec<f64>],
    extra: &[(f64, Vector3<f64>)],
) -> (f64, Vector3<f64>) {
    let mut st = LimbState::default();
    whole_body_com_of(
        model,
        |i| {
            limb_forward(&model.limbs[i], &qs[i], &mut st);
            limb_moment(&model.limbs[i], &st)
        },
        extra,
    )
}

/// [`whole_body_com`] from each limb's `Σ m_b c_b` (`moment(i)`, limb `i` in model order).
pub(crate) fn whole_body_com_of(
    model: &RobotModel,
    mut moment: impl FnMut(usize) -> Vector3<f64>,
    extra: &[(f64, Vector3<f64>)],
) -> (f64, Vector3<f64>) {
    let mut m = model.trunk_mass;
    let mut s = model.trunk_mass * model.trunk_com;
    for (i, limb) in model.limbs.iter().enumerate() {
        m += limb.joints.iter().map(|j| j.mass).sum::<f64>();
        s += moment(i);
    }
    for (em, ep) in extra {
        m += em;
        s += *em * ep;
    }
    (m, if m > 0.0 { s / m } else { Vector3::zeros() })
}

#[derive(Clone, Debug, PartialEq)]
pub enum IkStatus {
    Converged,
    /// No joint positions put the contact point there: the residual (m) where it stopped.
    Unreachable {
        residual: f64,
    },
    /// The target is reachable only with this joint beyond its limits.
    JointLimit {
        joint: String,
        position: f64,
        lower: f64,
        upper: f64,
    },
}

impl IkStatus {
    pub fn name(&self) -> &'static str {
        match self {
            IkStatus::Converged => "converged",
            IkStatus::Unreachable { .. } => "unreachable",
            IkStatus::JointLimit { .. } => "joint_limit",
        }
    }
}

#[derive(Clone, Debug, PartialEq)]
pub struct IkOutcome {
    pub status: IkStatus,
    pub q: Vec<f64>,
    pub iterations: usize,
    pub residual: f64,
    /// `Σ m_b c_b` over the limb's bodies at `q` (kg·m, trunk frame): its share of the
    /// whole-body CoM, from IK's last forward kinematics.
    pub moment: Vector3<f64>,
}

/// `Σ m_b c_b` over the limb's bodies in the state `st`.
pub(crate) fn limb_moment(limb: &LimbModel, st: &LimbState) -> Vector3<f64> {
    let mut s = Vector3::zeros();
    for (k, j) in limb.joints.iter().enumerate() {
        s += j.mass * st.com[k];
    }
    s
}

/// The outcome of IK with `st` the forward kinematics at `q`.
fn outcome(
    limb: &LimbModel,
    st: &LimbState,
    status: IkStatus,
    q: Vec<f64>,
    iterations: usize,
    residual: f64,
) -> IkOutcome {
    IkOutcome {
        status,
        q,
        iterations,
        residual,
        moment: limb_moment(limb, st),
    }
}

/// Contact-point error (m) at which IK has converged.
pub(crate) const IK_TOL: f64 = 1e-11;
const IK_MAX_ITERATIONS: usize = 100;
/// A redundant limb (more joints than the point's three coordinates) always starts from the
/// default pose, where an arm reaching far may need a few hundred steps near its singular
/// pose.
const IK_MAX_ITERATIONS_REDUNDANT: usize = 300;
const IK_MAX_STEP: f64 = 0.4;

fn newton(
    limb: &LimbModel,
    target: &Vector3<f64>,
    q: &mut [f64],
    clamp: bool,
    st: &mut LimbState,
) -> (usize, f64) {
    let n = limb.dof();
    let cap = if n > 3 {
        IK_MAX_ITERATIONS_REDUNDANT
    } else {
        IK_MAX_ITERATIONS
    };
    let mut err = f64::INFINITY;
    for it in 0..cap {
        limb_forward(limb, q, st);
        let e = target - st.foot;
        err = e.norm();
        if err <= IK_TOL {
            return (it, err);
        }
        if !err.is_finite() {
            return (it, f64::INFINITY);
        }
        // Damped least squares: dq = Jᵀ (J Jᵀ + λ² I)⁻¹ e, with λ → 0 as the error vanishes
        // (quadratic convergence away from singularities, bounded steps near them).
        let mut jjt = Matrix3::zeros();
        let mut cols = [Vector3::zeros(); MAX_LIMB_JOINTS];
        for k in 0..n {
            cols[k] = st.column(k);
            jjt += cols[k] * cols[k].transpose();
        }
        let lambda2 = (1e-3 * err).min(1e-4) * (1e-3 * err).min(1e-4) + 1e-14;
        let w = (jjt + Matrix3::identity() * lambda2)
            .lu()
            .solve(&e)
            .unwrap_or_else(Vector3::zeros);
        let mut dq = [0.0; MAX_LIMB_JOINTS];
        let mut big: f64 = 0.0;
        for k in 0..n {
            dq[k] = cols[k].dot(&w);
            big = big.max(dq[k].abs());
        }
        let s = if big > IK_MAX_STEP {
            IK_MAX_STEP / big
        } else {
            1.0
        };
        for k in 0..n {
            q[k] += s * dq[k];
            if clamp {
                let j = &limb.joints[k];
                q[k] = q[k].clamp(j.lower, j.upper);
            }
        }
    }
    limb_forward(limb, q, st);
    (cap, (target - st.foot).norm().min(err))
}

/// `Unreachable` at once (no iteration) when `target` is farther from the first joint than
/// the limb reaches ([`LimbModel::reach`]), with the pose `q`.
fn beyond_reach(
    limb: &LimbModel,
    target: &Vector3<f64>,
    q: &[f64],
    st: &mut LimbState,
) -> Option<IkOutcome> {
    let root = limb.joints.first()?.placement.translation.vector;
    let reach = limb.reach();
    let excess = (target - root).norm() - reach;
    if excess.is_nan() || excess <= 1e-9 * reach.max(1.0) {
        return None;
    }
    limb_forward(limb, q, st);
    let res = (target - st.foot).norm();
    let status = IkStatus::Unreachable { residual: res };
    Some(outcome(limb, st, status, q.to_vec(), 0, res))
}

/// Joint positions that put the limb's contact point at `target` (trunk frame), starting
/// from the default pose.
pub fn limb_ik(limb: &LimbModel, target: &Vector3<f64>) -> IkOutcome {
    let mut st = LimbState::default();
    let mut q = limb.default.clone();
    if let Some(out) = beyond_reach(limb, target, &q, &mut st) {
        return out;
    }
    let (it, res) = newton(limb, target, &mut q, false, &mut st);
    if res > IK_TOL * 100.0 {
        let status = IkStatus::Unreachable { residual: res };
        return outcome(limb, &st, status, q, it, res);
    }
    let violated = limb
        .joints
        .iter()
        .zip(&q)
        .position(|(j, &v)| v < j.lower - 1e-12 || v > j.upper + 1e-12);
    let Some(bad) = violated else {
        return outcome(limb, &st, IkStatus::Converged, q, it, res);
    };
    // Another branch may be within the limits: retry projected onto them.
    let mut qc = limb.default.clone();
    let (it2, res2) = newton(limb, target, &mut qc, true, &mut st);
    if res2 <= IK_TOL * 100.0 {
        return outcome(limb, &st, IkStatus::Converged, qc, it + it2, res2);
    }
    let j = &limb.joints[bad];
    let status = IkStatus::JointLimit {
        joint: j.name.clone(),
        position: q[bad],
        lower: j.lower,
        upper: j.upper,
    };
    limb_forward(limb, &q, &mut st);
    outcome(limb, &st, status, q, it + it2, res)
}

/// [`limb_ik`] started from `seed` (a solution for a nearby target) instead of the default
/// pose; where that does not converge within the joint limits, [`limb_ik`] itself.
///
/// A redundant limb (more than three joints: a humanoid's arm or leg) ignores the seed: its
/// joints that put the point at a target form a manifold, and which of them Newton's method
/// lands on depends on where it starts. From the seed the posture, and with it the torque
/// limits at the contact, would depend on the path by which the target was reached (the
/// order of a region's evaluations); from the default pose it is a function of the target.
pub fn limb_ik_from(limb: &LimbModel, target: &Vector3<f64>, seed: &[f64]) -> IkOutcome {
    if limb.dof() > 3 {
        return limb_ik(limb, target);
    }
    let mut st = LimbState::default();
    let mut q = seed.to_vec();
    if let Some(out) = beyond_reach(limb, target, &q, &mut st) {
        return out;
    }
    let (it, res) = newton(limb, target, &mut q, false, &mut st);
    let within = limb
        .joints
        .iter()
        .zip(&q)
        .all(|(j, &v)| v >= j.lower - 1e-12 && v <= j.upper + 1e-12);
    if res <= IK_TOL * 100.0 && within {
        return outcome(limb, &st, IkStatus::Converged, q, it, res);
    }
    limb_ik(limb, target)
}

/// The 3 × n Jacobian by central finite differences of the contact point, for tests.
pub fn jacobian_fd(limb: &LimbModel, q: &[f64], h: f64) -> DMatrix<f64> {
    let n = limb.dof();
    let mut st = LimbState::default();
    let mut jac = DMatrix::zeros(3, n);
    let mut qq = q.to_vec();
    for k in 0..n {
        qq[k] = q[k] + h;
        limb_forward(limb, &qq, &mut st);
        let p = st.foot;
        qq[k] = q[k] - h;
        limb_forward(limb, &qq, &mut st);
        let d = (p - st.foot) / (2.0 * h);
        jac.set_column(k, &DVector::from_column_slice(d.as_slice()));
        qq[k] = q[k];
    }
    jac
}
