//! Layer 3 (feasibility) — may use: math, lp, geometry.
//!
//! A stance and its static-equilibrium program (Eq. 5-1, 5-12), in full 6-D.
//!
//! Variables `z = (c_x, c_y, f_1, …, f_nc)` — each force as itself or as the weights of its
//! friction pyramid's generators ([`build_program`]) — forces in **body-weight units**
//! (`f / W` with `W = m‖g‖`): the program is then of order one, which every solver prefers
//! (with forces in newtons ~1 % of interior-point solves end `InsufficientProgress`).
//!
//! With `G = m g + f_ext` the non-contact force at the CoM `c = (c_x, c_y, c_z)`
//! (`c_z = com_height`), equilibrium is
//! * `Σ f_i = −G`,
//! * `Σ p_i × f_i + c × G + τ_ext = 0` (moments about the world origin),
//!
//! and the constraints of the region kind are added per contact: friction (`n·f ≤ f_max`,
//! and the pyramid — as non-negative weights of its generators for the simplex, as rows for
//! Clarabel — or a second-order cone) for unilateral contacts in the friction and feasible
//! regions, the force polytope `g − τ_max ≤ Jᵀ f ≤ g − τ_min` in the actuation and feasible
//! regions (bounded torque variables for the simplex, rows for Clarabel). Bilateral contacts
//! have no friction constraints. The CoM is bounded by the clip
//! box, which keeps every program bounded; a support point on the box means the region is
//! unbounded in that direction.

use super::contact::{
    pyramid_generators, pyramid_rows, tangent_basis, Contact, ContactKind, FrictionModel,
};
use super::polytope::SharedActuation;
use crate::lp::{Backend, Program, SocBlock};
use crate::math::*;

/// Which constraints the region honours (Eq. 5-14 … 5-16).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum RegionKind {
    /// `Y_f`: friction and unilaterality only.
    Friction,
    /// `Y_a`: torque limits only (feet may pull).
    Actuation,
    /// `Y_fa`: both.
    Feasible,
}

impl RegionKind {
    pub fn name(self) -> &'static str {
        match self {
            RegionKind::Friction => "friction",
            RegionKind::Actuation => "actuation",
            RegionKind::Feasible => "feasible",
        }
    }
    fn friction(self) -> bool {
        self != RegionKind::Actuation
    }
    fn actuation(self) -> bool {
        self != RegionKind::Friction
    }
}

/// Everything that defines the set of feasible CoM positions.
#[derive(Clone, Debug, PartialEq)]
pub struct Stance {
    /// Total robot mass (kg).
    pub mass: f64,
    pub gravity: Vec3,
    /// Force (N) and torque (N·m) applied at the CoM besides gravity.
    pub external_force: Vec3,
    pub external_torque: Vec3,
    /// CoM height `c_z` (m): matters only when `G` is not vertical.
    pub com_height: f64,
    pub friction: FrictionModel,
    pub contacts: Vec<Contact>,
    /// Limbs that touch at several of `contacts` (soles); empty for point feet.
    pub shared: Vec<SharedActuation>,
}

impl Stance {
    /// A stance with standard gravity, no external wrench and outer 4-edge pyramids.
    pub fn new(mass: f64, contacts: Vec<Contact>) -> Self {
        Stance {
            mass,
            gravity: [0.0, 0.0, -STANDARD_GRAVITY],
            external_force: [0.0; 3],
            external_torque: [0.0; 3],
            com_height: 0.0,
            friction: FrictionModel::default(),
            contacts,
            shared: Vec::new(),
        }
    }

    /// Whether contact `i`'s forces are bound by torque limits: its own actuation, or a
    /// sole's.
    pub fn actuated(&self, i: usize) -> bool {
        self.contacts[i].actuation.is_some() || self.shared.iter().any(|s| s.contacts.contains(&i))
    }

    /// The force unit `W` (N): the weight `m‖g‖`, or the external force without gravity.
    pub(crate) fn force_unit(&self) -> f64 {
        let w = self.mass * norm3(self.gravity);
        if w > 0.0 {
            w
        } else {
            norm3(self.external_force).max(1.0)
        }
    }

    /// Index of `c_x` in the program of [`build_program`] (`c_y` follows).
    pub(crate) fn com_index(&self) -> usize {
        0
    }

    /// The horizontal centroid of the contact points.
    pub(crate) fn contact_centroid(&self) -> Vec2 {
        let k = self.contacts.len().max(1) as f64;
        let s = self.contacts.iter().fold([0.0, 0.0], |s, c| {
            [s[0] + c.position[0], s[1] + c.position[1]]
        });
        [s[0] / k, s[1] / k]
    }
}

/// Bounds of the CoM variables: the clip box `[lo, hi]`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ComBox {
    pub lo: Vec2,
    pub hi: Vec2,
}

/// How contact `i`'s force enters the program: as itself (three free variables) or as a
/// non-negative combination of its friction pyramid's generators.
enum ForceBlock {
    Force,
    Generators(Vec<Vec3>),
}

impl ForceBlock {
    fn len(&self) -> usize {
        match self {
            ForceBlock::Force => 3,
            ForceBlock::Generators(g) => g.len(),
        }
    }

    /// Writes the coefficients of `r·f` into the block's slice of a row.
    fn put(&self, r: Vec3, out: &mut [f64]) {
        match self {
            ForceBlock::Force => out.copy_from_slice(&r),
            ForceBlock::Generators(g) => {
                for (o, g) in out.iter_mut().zip(g) {
                    *o = dot3(r, *g);
                }
            }
        }
    }
}

/// Builds the program of `kind` into `p` (reusing its allocations). With `homogeneous` every
/// right-hand side is zero: the recession cone of the same set.
///
/// Variables: `c_x, c_y` (bounded by `com_box`), then one block per contact. For the simplex
/// (the generator form): the generator weights `λ ≥ 0` of a unilateral contact's friction
/// pyramid where friction applies (the force is `Σ λ_k g_k`: the pyramid needs no rows),
/// otherwise the force itself (three free variables: bilateral contacts, the actuation
/// region), then one bounded torque variable per limited joint; a region's program keeps
/// the six equilibrium rows and one row per torque. For Clarabel (`backend`, or a cone
/// program): the forces, with pyramid rows or second-order cones, and two torque rows per
/// joint.
pub fn build_program(
    stance: &Stance,
    kind: RegionKind,
    com_box: ComBox,
    homogeneous: bool,
    backend: Backend,
    p: &mut Program,
) {
    // The generator form is for the simplex; Clarabel (asked for, or for the cone) gets the
    // rows form — forces, pyramid rows, torque rows — on which its infeasibility
    // certificates are the more reliable (with torque variables it ends some infeasible
    // programs `NumericalError` instead of infeasible).
    let cone = kind.friction()
        && stance.friction == FrictionModel::Cone
        && stance
            .contacts
            .iter()
            .any(|c| c.kind == ContactKind::Unilateral);
    let generators = backend != Backend::Clarabel && !cone;
    let blocks: Vec<ForceBlock> = stance
        .contacts
        .iter()
        .map(|c| {
            let pyramid = generators
                && kind.friction()
                && c.kind == ContactKind::Unilateral
                && stance.friction != FrictionModel::Cone;
            if pyramid {
                ForceBlock::Generators(pyramid_generators(c.normal, c.mu, stance.friction))
            } else {
                ForceBlock::Force
            }
        })
        .collect();
    let mut at = Vec::with_capacity(blocks.len());
    let mut n = 2;
    for b in &blocks {
        at.push(n);
        n += b.len();
    }
    // One torque variable per limited joint of each contact's own actuation, after the
    // forces.
    let torques = n;
    if generators && kind.actuation() {
        n += stance
            .contacts
            .iter()
            .filter_map(|c| c.actuation.as_ref())
            .map(|a| a.limited_joints().count())
            .sum::<usize>();
    }
    let ci = stance.com_index();
    let w = stance.force_unit();
    let h = if homogeneous { 0.0 } else { 1.0 };
    p.n = n;
    p.eq.clear();
    p.eq_rhs.clear();
    p.le.clear();
    p.le_rhs.clear();
    p.socs.clear();
    p.lower.clear();
    p.lower.resize(n, f64::NEG_INFINITY);
    p.upper.clear();
    p.upper.resize(n, f64::INFINITY);
    p.lower[ci] = com_box.lo[0];
    p.lower[ci + 1] = com_box.lo[1];
    p.upper[ci] = com_box.hi[0];
    p.upper[ci + 1] = com_box.hi[1];
    for (b, &k) in blocks.iter().zip(&at) {
        if let ForceBlock::Generators(g) = b {
            p.lower[k..k + g.len()].fill(0.0);
        }
    }
    // `r·f_i` into contact i's slice of `row`.
    let put = |row: &mut [f64], i: usize, r: Vec3| {
        let b = &blocks[i];
        b.put(r, &mut row[at[i]..at[i] + b.len()]);
    };

    let g = [
        (stance.mass * stance.gravity[0] + stance.external_force[0]) / w,
        (stance.mass * stance.gravity[1] + stance.external_force[1]) / w,
        (stance.mass * stance.gravity[2] + stance.external_force[2]) / w,
    ];
    let cz = stance.com_height;
    let t = scale3(stance.external_torque, 1.0 / w);
    let mut row = vec![0.0; n];
    // Force balance.
    for k in 0..3 {
        row.fill(0.0);
        let mut e = [0.0; 3];
        e[k] = 1.0;
        for i in 0..blocks.len() {
            put(&mut row, i, e);
        }
        p.push_eq(&row, -g[k] * h);
    }
    // Moment balance about the origin: Σ [p_i]× f_i + c × G = −τ_ext.
    // c × G = (c_y G_z − c_z G_y, c_z G_x − c_x G_z, c_x G_y − c_y G_x).
    let com_coef = [[0.0, g[2]], [-g[2], 0.0], [g[1], -g[0]]];
    let com_const = [-cz * g[1], cz * g[0], 0.0];
    for k in 0..3 {
        row.fill(0.0);
        for (i, c) in stance.contacts.iter().enumerate() {
            let q = c.position;
            let skew = [[0.0, -q[2], q[1]], [q[2], 0.0, -q[0]], [-q[1], q[0], 0.0]];
            put(&mut row, i, skew[k]);
        }
        row[ci] = com_coef[k][0];
        row[ci + 1] = com_coef[k][1];
        p.push_eq(&row, -(t[k] + com_const[k]) * h);
    }
    // Per-contact inequalities.
    for (i, c) in stance.contacts.iter().enumerate() {
        let mut push = |r: Vec3, rhs: f64, p: &mut Program| {
            row.fill(0.0);
            put(&mut row, i, r);
            p.push_le(&row, rhs * h);
        };
        if kind.friction() && c.kind == ContactKind::Unilateral {
            if let ForceBlock::Force = blocks[i] {
                if stance.friction == FrictionModel::Cone {
                    // ‖(t·f, b·f)‖ ≤ μ n·f.
                    let (tb, bb) = tangent_basis(c.normal);
                    let mut blk = SocBlock {
                        u: vec![0.0; n],
                        t: vec![0.0; n],
                        b: vec![0.0; n],
                    };
                    put(&mut blk.u, i, scale3(c.normal, c.mu));
                    put(&mut blk.t, i, tb);
                    put(&mut blk.b, i, bb);
                    p.socs.push(blk);
                }
                for r in pyramid_rows(c.normal, c.mu, stance.friction) {
                    push(r, 0.0, p);
                }
                // n·f ≥ 0: implied by the pyramid rows only when μ > 0.
                if c.mu <= 1e-12 || stance.friction == FrictionModel::Cone {
                    push(scale3(c.normal, -1.0), 0.0, p);
                }
            }
            if let Some(fmax) = c.max_normal_force {
                push(c.normal, fmax / w, p);
            }
        }
        if !generators && kind.actuation() {
            if let Some(act) = &c.actuation {
                for (r, b) in act.h_form() {
                    push(r, b / w, p);
                }
            }
        }
    }
    // Torque limits: the joint torque τ_j = g_j − J_jᵀ f as a bounded variable
    // s_j = J_jᵀ f / W ∈ [(g_j − τ_max) / W, (g_j − τ_min) / W], defined by one equality row in
    // which it is the only new column (the simplex starts it basic there, like a slack, when
    // the gravity torque is within the limits).
    if generators && kind.actuation() {
        let mut v = torques;
        for (i, c) in stance.contacts.iter().enumerate() {
            let Some(act) = &c.actuation else { continue };
            for j in act.limited_joints() {
                let g = act.gravity_torque[j];
                let (tmax, tmin) = (act.torque_max[j], act.torque_min[j]);
                p.lower[v] = if tmax.is_finite() {
                    (g - tmax) / w * h
                } else {
                    f64::NEG_INFINITY
                };
                p.upper[v] = if tmin.is_finite() {
                    (g - tmin) / w * h
                } else {
                    f64::INFINITY
                };
                row.fill(0.0);
                put(&mut row, i, act.columns[j]);
                row[v] = -1.0;
                p.push_eq(&row, 0.0);
                v += 1;
            }
        }
    }
    // Soles: one torque row per joint over all of the limb's contact points.
    if kind.actuation() {
        for s in &stance.shared {
            for (rs, b) in s.h_form() {
                row.fill(0.0);
                for (&i, r) in s.contacts.iter().zip(&rs) {
                    put(&mut row, i, *r);
                }
                p.push_le(&row, b / w * h);
            }
        }
    }
}
