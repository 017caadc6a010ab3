//! Layer 6 (analysis) — the wrench-polytope analysis of a stance (thesis Ch. 4): the FWP of
//! its contacts and the feasibility factor of its static gravito-inertial wrench, against the
//! FWP and against the CWC capped like it, both about their vertex means (`eval`'s `fwp`
//! problem rates arbitrary wrenches; this is what a job row holds).

use crate::feasibility::Stance;
use crate::math::Vec3;
use crate::wrench::{
    capped_cwc, factor_direct, gravito_inertial, vertex_mean, wrench_polytope, WrenchSet,
    WrenchStatus,
};

/// The wrench-polytope outcome of one stance.
#[derive(Clone, Debug, PartialEq)]
pub struct StaticFactor {
    pub status: WrenchStatus,
    /// The FWP's vertex count (when it was built).
    pub vertices: Option<usize>,
    /// `s` of the static wrench against the FWP, and against the capped CWC (`None` where
    /// the polytope failed or the wrench is off a flat polytope's span).
    pub factor: Option<f64>,
    pub cwc_factor: Option<f64>,
}

/// The FWP of `stance` and the factors of the static wrench of its mass at `com`.
pub fn static_factor(stance: &Stance, com: Vec3) -> StaticFactor {
    let fwp = wrench_polytope(&stance.contacts, stance.friction, WrenchSet::Feasible);
    let mut out = StaticFactor {
        status: fwp.status,
        vertices: None,
        factor: None,
        cwc_factor: None,
    };
    if fwp.status == WrenchStatus::Ok {
        let w = gravito_inertial(stance.mass, com, [0.0; 3], [0.0; 3], stance.gravity);
        let c = vertex_mean(&fwp.vertices);
        out.vertices = Some(fwp.vertices.len());
        out.factor = factor_direct(&fwp.cones, &c, &w);
        let cwc = capped_cwc(&stance.contacts, stance.friction, &fwp);
        if cwc.status == WrenchStatus::Ok {
            let cc = vertex_mean(&cwc.vertices);
            out.cwc_factor = factor_direct(&cwc.cones, &cc, &w);
        }
    }
    out
}

/// The row of the wrench-polytope analysis of the stance `ms`.
pub fn row(ms: &crate::robot::stance::ModelStance) -> super::Row {
    let f = static_factor(&ms.stance, ms.com);
    super::Row {
        status: f.status.name().into(),
        com: Some(ms.com),
        mass: Some(ms.stance.mass),
        wrench_vertices: f.vertices.map(|n| n as u32),
        feasibility_factor: f.factor,
        cwc_factor: f.cwc_factor,
        ..super::Row::default()
    }
}
