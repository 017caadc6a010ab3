//! Layer 4 (robot). Model-based stances (SPEC §2.4, §4.2): the trunk pose and the world
//! contact positions → IK per stance limb → Jacobians in world axes, gravity torques, torque
//! limits and the whole-body CoM → a [`Stance`] for the region computation.
//!
//! The trunk orientation is roll/pitch/yaw, `R = R_z(yaw) R_y(pitch) R_x(roll)` (URDF's
//! convention). A stance limb's target in the trunk frame is `Rᵀ (p − t)`; its Jacobian in
//! world axes is `R J`; its gravity torques use gravity in the trunk frame, `Rᵀ γ`. Limbs not
//! in contact keep their default pose (they count in the CoM). A payload is a point mass on
//! the trunk (trunk frame). The stance's mass is the model's plus the payload, its
//! `com_height` the whole-body CoM height.

use super::kinematics::{
    limb_forward, limb_ik, limb_ik_from, limb_moment, whole_body_com_of, IkOutcome, IkStatus,
    LimbState,
};
use super::model::RobotModel;
use crate::feasibility::{
    Contact, ContactKind, FrictionModel, LegActuation, SharedActuation, Stance,
};
use crate::math::Vec3;
use nalgebra::{Rotation3, Vector3};

#[derive(Clone, Copy, Debug, PartialEq)]
pub struct TrunkPose {
    pub position: Vec3,
    /// Roll, pitch, yaw (rad).
    pub rpy: Vec3,
}

impl TrunkPose {
    pub fn rotation(&self) -> Rotation3<f64> {
        Rotation3::from_euler_angles(self.rpy[0], self.rpy[1], self.rpy[2])
    }
}

/// A point mass carried by the trunk.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Payload {
    pub mass: f64,
    /// Trunk frame (m).
    pub position: Vec3,
}

#[derive(Clone, Debug, PartialEq)]
pub struct LimbContact {
    /// Index of the limb in the model.
    pub limb: usize,
    /// World frame.
    pub position: Vec3,
    pub normal: Vec3,
    pub mu: f64,
    pub kind: ContactKind,
    pub max_normal_force: Option<f64>,
}

/// Everything a model-based stance needs besides the model.
#[derive(Clone, Debug, PartialEq)]
pub struct ModelStanceSpec {
    pub trunk: TrunkPose,
    pub contacts: Vec<LimbContact>,
    pub payload: Option<Payload>,
    pub gravity: Vec3,
    pub external_force: Vec3,
    pub external_torque: Vec3,
    pub friction: FrictionModel,
}

impl ModelStanceSpec {
    /// The trunk level at `trunk` (no rotation), limb `i` touching at `foot` with a flat
    /// unilateral contact (normal +z) of friction `mu` for each `(i, foot)`; standard
    /// gravity, no payload, no external wrench, the default friction model.
    pub fn flat(trunk: Vec3, feet: impl IntoIterator<Item = (usize, Vec3)>, mu: f64) -> Self {
        ModelStanceSpec {
            trunk: TrunkPose {
                position: trunk,
                rpy: [0.0; 3],
            },
            contacts: feet
                .into_iter()
                .map(|(limb, position)| LimbContact {
                    limb,
                    position,
                    normal: [0.0, 0.0, 1.0],
                    mu,
                    kind: ContactKind::Unilateral,
                    max_normal_force: None,
                })
                .collect(),
            payload: None,
            gravity: [0.0, 0.0, -crate::math::STANDARD_GRAVITY],
            external_force: [0.0; 3],
            external_torque: [0.0; 3],
            friction: FrictionModel::default(),
        }
    }
}

/// A built model-based stance.
#[derive(Clone, Debug, PartialEq)]
pub struct ModelStance {
    pub stance: Stance,
    /// Joint positions of every limb (model order).
    pub joint_positions: Vec<Vec<f64>>,
    /// Whole-body CoM, world frame.
    pub com: Vec3,
    /// IK of each stance limb, in contact order.
    pub ik: Vec<IkOutcome>,
    /// Each stance limb's actuation at its foot point, in contact order (a sole's corners
    /// are the stance's contacts; this is the limb's own view).
    pub limbs: Vec<LegActuation>,
}

/// The outcome of building a stance: IK failures are data.
#[derive(Clone, Debug, PartialEq)]
pub enum StanceOutcome {
    Ready(ModelStance),
    /// At least one stance limb has no IK solution within its limits; `ik` as in
    /// [`ModelStance::ik`], `joint_positions` where IK stopped.
    IkFailed {
        ik: Vec<IkOutcome>,
        joint_positions: Vec<Vec<f64>>,
    },
}

/// Builds the stance of `spec` on `model`.
pub fn build_stance(model: &RobotModel, spec: &ModelStanceSpec) -> StanceOutcome {
    build_stance_from(model, spec, None)
}

/// The stance limbs' IK, from `seeds` (every limb's joint positions) or the default pose:
/// all joint positions (the swing limbs' default) and each stance limb's outcome.
fn solve_ik(
    model: &RobotModel,
    spec: &ModelStanceSpec,
    seeds: Option<&[Vec<f64>]>,
) -> (Vec<Vec<f64>>, Vec<IkOutcome>) {
    let r = spec.trunk.rotation();
    let t = Vector3::from(spec.trunk.position);
    let mut qs: Vec<Vec<f64>> = model.limbs.iter().map(|l| l.default.clone()).collect();
    let mut iks = Vec::with_capacity(spec.contacts.len());
    for c in &spec.contacts {
        let target = r.inverse() * (Vector3::from(c.position) - t);
        let limb = &model.limbs[c.limb];
        let ik = match seeds {
            Some(s) => limb_ik_from(limb, &target, &s[c.limb]),
            None => limb_ik(limb, &target),
        };
        qs[c.limb] = ik.q.clone();
        iks.push(ik);
    }
    (qs, iks)
}

/// The whole-body CoM (world) of `spec`'s pose, IK started from `seeds` (updated to the
/// solution); `None` when a stance limb's IK fails. What [`build_stance_from`] would report
/// as `com`, without building the contacts.
pub(crate) fn pose_com(
    model: &RobotModel,
    spec: &ModelStanceSpec,
    seeds: &mut Vec<Vec<f64>>,
) -> Option<Vec3> {
    let (qs, iks) = solve_ik(model, spec, Some(seeds));
    if iks.iter().any(|k| k.status != IkStatus::Converged) {
        return None;
    }
    let (_, com_w) = pose_mass_com(model, spec, &qs, &iks);
    *seeds = qs;
    Some([com_w.x, com_w.y, com_w.z])
}

/// Whole-body mass and world CoM at joint positions `qs`, the payload included; the stance
/// limbs' shares from their IK (`iks`, in contact order), the others' at `qs`.
fn pose_mass_com(
    model: &RobotModel,
    spec: &ModelStanceSpec,
    qs: &[Vec<f64>],
    iks: &[IkOutcome],
) -> (f64, Vector3<f64>) {
    let extra: Vec<(f64, Vector3<f64>)> = spec
        .payload
        .iter()
        .map(|p| (p.mass, Vector3::from(p.position)))
        .collect();
    let mut st = LimbState::default();
    let (mass, com_t) = whole_body_com_of(
        model,
        |i| match spec.contacts.iter().position(|c| c.limb == i) {
            Some(k) => iks[k].moment,
            None => {
                limb_forward(&model.limbs[i], &qs[i], &mut st);
                limb_moment(&model.limbs[i], &st)
            }
        },
        &extra,
    );
    (
        mass,
        Vector3::from(spec.trunk.position) + spec.trunk.rotation() * com_t,
    )
}

/// [`build_stance`] with the IK started from `seeds` (every limb's joint positions, e.g. a
/// nearby pose's) instead of the default pose.
pub(crate) fn build_stance_from(
    model: &RobotModel,
    spec: &ModelStanceSpec,
    seeds: Option<&[Vec<f64>]>,
) -> StanceOutcome {
    let r = spec.trunk.rotation();
    let g_trunk = r.inverse() * Vector3::from(spec.gravity);
    let (qs, iks) = solve_ik(model, spec, seeds);
    if iks.iter().any(|k| k.status != IkStatus::Converged) {
        return StanceOutcome::IkFailed {
            ik: iks,
            joint_positions: qs,
        };
    }
    let (mass, com_w) = pose_mass_com(model, spec, &qs, &iks);
    let mut st = LimbState::default();
    let mut contacts = Vec::with_capacity(spec.contacts.len());
    let mut shared = Vec::new();
    let mut limbs = Vec::with_capacity(spec.contacts.len());
    for c in &spec.contacts {
        let limb = &model.limbs[c.limb];
        limb_forward(limb, &qs[c.limb], &mut st);
        let mut gt = vec![0.0; limb.dof()];
        st.gravity_torques(limb, &g_trunk, &mut gt);
        let columns: Vec<Vec3> = (0..limb.dof())
            .map(|k| {
                let v = r * st.column(k);
                [v.x, v.y, v.z]
            })
            .collect();
        let actuation = LegActuation {
            columns,
            gravity_torque: gt,
            torque_max: limb.joints.iter().map(|j| j.torque_max).collect(),
            torque_min: limb.joints.iter().map(|j| j.torque_min).collect(),
        };
        let point = |position: Vec3, actuation: Option<LegActuation>| Contact {
            position,
            normal: c.normal,
            mu: c.mu,
            kind: c.kind,
            max_normal_force: c.max_normal_force,
            actuation,
        };
        match &limb.sole {
            None => contacts.push(point(c.position, Some(actuation.clone()))),
            Some(sole) => {
                // The sole's points in the contact plane, x along the trunk's heading.
                let n = Vector3::from(c.normal).normalize();
                let heading = r * Vector3::x();
                let t1 = (heading - n * n.dot(&heading))
                    .try_normalize(1e-9)
                    .unwrap_or_else(|| n.cross(&Vector3::y()).normalize());
                let t2 = n.cross(&t1);
                let angular: Vec<Vec3> = (0..limb.dof())
                    .map(|k| {
                        let w = if st.prismatic[k] {
                            Vector3::zeros()
                        } else {
                            r * st.axis[k]
                        };
                        [w.x, w.y, w.z]
                    })
                    .collect();
                let first = contacts.len();
                let mut points = Vec::new();
                for [a, b] in sole.points() {
                    let p = Vector3::from(c.position) + t1 * a + t2 * b;
                    points.push([p.x, p.y, p.z]);
                    contacts.push(point([p.x, p.y, p.z], None));
                }
                shared.push(SharedActuation::at_points(
                    &actuation,
                    &angular,
                    c.position,
                    &points,
                    (first..contacts.len()).collect(),
                ));
            }
        }
        limbs.push(actuation);
    }
    StanceOutcome::Ready(ModelStance {
        stance: Stance {
            mass,
            gravity: spec.gravity,
            external_force: spec.external_force,
            external_torque: spec.external_torque,
            com_height: com_w.z,
            friction: spec.friction,
            contacts,
            shared,
        },
        joint_positions: qs,
        com: [com_w.x, com_w.y, com_w.z],
        ik: iks,
        limbs,
    })
}
