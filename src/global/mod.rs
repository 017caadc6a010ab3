//! Layer 5 (global) — may use: math, bounds, lp, geometry, feasibility, robot, rayon.
//!
//! Global regions and volumes (thesis §5-3-3, §5-3-4, §5-4; SPEC §2.5): CoM positions at
//! which the robot, with its footholds fixed and its trunk moved horizontally (height and
//! orientation fixed), can hold its weight — every stance foot reachable within the joint
//! limits and the CoM inside its own local region.
//!
//! * [`place_trunk`] — the trunk position whose whole-body CoM lands on a given xy (fixed
//!   point iteration: the CoM moves with the trunk, the legs' share of it through IK);
//! * [`membership`] — is a CoM xy globally feasible, and by what margin;
//! * [`global_region`] with a [`GlobalMethod`]:
//!   * [`sip()`] — the Sequential Iterative Projection (Alg. 3): along each of `k` directions
//!     from the default CoM, march `ĉ` towards `e`, the farthest point of the local region of
//!     the configuration at `ĉ` on the ray, until `‖e − ĉ‖ < ε`; the converged points are
//!     the vertices of `G`. `e` is one LP ([`crate::feasibility::ray_exit`]), not a whole
//!     local region;
//!   * [`grid`] and [`voronoi`] ([`sampled`]) — local regions at a lattice of resolution `h`,
//!     or at `n` seeded uniform samples, inside the sampling domain `Y_f` (the friction
//!     region, which does not depend on the configuration, cut to the box the limbs can
//!     reach); each globally feasible sample contributes its local region clipped to its
//!     cell (grid square or Voronoi cell); `G` is the convex hull of the pieces. Samples are
//!     evaluated in parallel (rayon's current pool) and merged in sample order, so the result
//!     does not depend on the thread count;
//! * [`volume()`] — `G` at a list of trunk heights, the convex hull of the stacked slices and
//!   its volume, with the heights where the region vanishes and why.

pub mod sampled;
pub mod sip;
pub mod volume;

pub use sampled::{grid, sampling_domain, voronoi, voronoi_cells, SampleOutcome};
pub use sip::{sip, SipConfig, SipDirection, SipStatus};
pub use volume::{volume, Slice, SliceStatus, Volume};

use crate::feasibility::{compute_region, RegionConfig, RegionKind, RegionStatus, RegionWorkspace};
use crate::geometry::ConvexPolygon;
use crate::math::*;
use crate::robot::stance::{build_stance, ModelStance, ModelStanceSpec, StanceOutcome};
use crate::robot::RobotModel;

/// CoM placement tolerance (m) and iteration cap of [`place_trunk`].
const PLACE_TOL: f64 = 1e-10;
const PLACE_MAX: usize = 50;

/// The stance with the trunk moved horizontally so that the whole-body CoM xy is `com`;
/// `None` when IK fails on the way or the iteration does not settle. The map from trunk xy
/// to CoM xy is the identity plus the limbs' small share, so Broyden's method from the unit
/// Jacobian converges in a few stance builds.
pub fn place_trunk(model: &RobotModel, spec: &ModelStanceSpec, com: Vec2) -> Option<ModelStance> {
    let mut s = spec.clone();
    let mut b = [[1.0, 0.0], [0.0, 1.0]];
    let mut prev: Option<(Vec2, Vec2)> = None;
    for _ in 0..PLACE_MAX {
        let StanceOutcome::Ready(ms) = build_stance(model, &s) else {
            return None;
        };
        let p = [s.trunk.position[0], s.trunk.position[1]];
        let f = sub2([ms.com[0], ms.com[1]], com);
        if norm2(f) < PLACE_TOL {
            return Some(ms);
        }
        if let Some((pp, fp)) = prev {
            // Broyden's update: B += (Δf − B Δp) Δpᵀ / |Δp|².
            let dp = sub2(p, pp);
            let df = sub2(f, fp);
            let n2 = dot2(dp, dp);
            if n2 > 0.0 {
                let r = [
                    df[0] - (b[0][0] * dp[0] + b[0][1] * dp[1]),
                    df[1] - (b[1][0] * dp[0] + b[1][1] * dp[1]),
                ];
                for (i, ri) in r.iter().enumerate() {
                    b[i][0] += ri * dp[0] / n2;
                    b[i][1] += ri * dp[1] / n2;
                }
            }
        }
        let det = b[0][0] * b[1][1] - b[0][1] * b[1][0];
        let step = if det.abs() > 0.2 {
            [
                (b[1][1] * f[0] - b[0][1] * f[1]) / det,
                (-b[1][0] * f[0] + b[0][0] * f[1]) / det,
            ]
        } else {
            b = [[1.0, 0.0], [0.0, 1.0]];
            f
        };
        prev = Some((p, f));
        s.trunk.position[0] -= step[0];
        s.trunk.position[1] -= step[1];
    }
    None
}

/// Whether the CoM xy `com` is globally feasible for `kind`: `Some(margin)` (the CoM's signed
/// distance to its own local region, ≥ 0 when feasible), `None` when the trunk cannot be
/// placed (IK) or the local region is empty.
pub fn membership(
    model: &RobotModel,
    spec: &ModelStanceSpec,
    com: Vec2,
    kind: RegionKind,
    cfg: &RegionConfig,
    ws: &mut RegionWorkspace,
) -> Option<f64> {
    let ms = place_trunk(model, spec, com)?;
    let r = compute_region(&ms.stance, kind, cfg, ws);
    if r.status == RegionStatus::Empty {
        return None;
    }
    r.polygon.signed_distance(com)
}

/// How a global region is computed.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum GlobalMethod {
    Sip(SipConfig),
    /// A lattice of spacing `resolution` (m), aligned with the origin.
    Grid {
        resolution: f64,
    },
    /// `samples` samples in the domain from `seed`, the fraction `refine` of them in the
    /// boundary cells of the others ([`voronoi`]).
    Voronoi {
        samples: usize,
        seed: u64,
        refine: f64,
    },
}

impl GlobalMethod {
    pub fn name(&self) -> &'static str {
        match self {
            GlobalMethod::Sip(_) => "sip",
            GlobalMethod::Grid { .. } => "grid",
            GlobalMethod::Voronoi { .. } => "voronoi",
        }
    }
}

/// The status of a whole global region.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum GlobalStatus {
    Ok,
    /// SIP: at least one direction did not converge (its point is left out of the hull).
    NotConverged,
    /// The trunk cannot be placed at its default position (a foothold out of reach).
    IkFailure,
    /// No feasible CoM was found.
    Empty,
    /// Grid: the lattice of the domain has more than [`crate::bounds::MAX_SAMPLES`] points
    /// (nothing is evaluated; give a coarser resolution).
    TooManySamples,
}

impl GlobalStatus {
    pub fn name(self) -> &'static str {
        match self {
            GlobalStatus::Ok => "ok",
            GlobalStatus::NotConverged => "not_converged",
            GlobalStatus::IkFailure => "ik_failure",
            GlobalStatus::Empty => "empty",
            GlobalStatus::TooManySamples => "too_many_samples",
        }
    }
}

/// Per-outcome sample counts of the grid and Voronoi methods.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct SampleCounts {
    pub total: usize,
    pub feasible: usize,
    /// The trunk placed, the CoM outside its own local region.
    pub outside: usize,
    /// The trunk could not be placed (IK).
    pub unreachable: usize,
    /// The local region is empty.
    pub empty: usize,
    /// The local region failed (solver error or max solves).
    pub failed: usize,
}

#[derive(Clone, Debug, PartialEq)]
pub struct GlobalRegion {
    pub method: GlobalMethod,
    pub status: GlobalStatus,
    pub polygon: ConvexPolygon,
    pub area: f64,
    /// Local configurations evaluated: whole local regions for grid and Voronoi, ray LPs
    /// (the local region's boundary on the ray) for SIP.
    pub local_regions: usize,
    /// LP/SOCP solves in all.
    pub solves: usize,
    /// SIP only: one entry per direction.
    pub directions: Vec<SipDirection>,
    /// Grid and Voronoi only: every sample and its outcome, in sample order.
    pub samples: Vec<(Vec2, SampleOutcome)>,
    pub counts: SampleCounts,
    /// Grid and Voronoi only: the sampling domain.
    pub domain: ConvexPolygon,
}

impl GlobalRegion {
    fn failed(method: GlobalMethod, status: GlobalStatus) -> Self {
        GlobalRegion {
            method,
            status,
            polygon: ConvexPolygon::default(),
            area: 0.0,
            local_regions: 0,
            solves: 0,
            directions: Vec::new(),
            samples: Vec::new(),
            counts: SampleCounts::default(),
            domain: ConvexPolygon::default(),
        }
    }
}

/// The global region of `kind` by `method`, from the stance of `spec` (its trunk position
/// gives the default configuration; the trunk's height and orientation stay fixed).
pub fn global_region(
    model: &RobotModel,
    spec: &ModelStanceSpec,
    kind: RegionKind,
    cfg: &RegionConfig,
    method: &GlobalMethod,
    ws: &mut RegionWorkspace,
) -> GlobalRegion {
    match method {
        GlobalMethod::Sip(s) => sip(model, spec, kind, cfg, s, ws),
        GlobalMethod::Grid { resolution } => grid(model, spec, kind, cfg, *resolution, ws),
        GlobalMethod::Voronoi {
            samples,
            seed,
            refine,
        } => voronoi(model, spec, kind, cfg, *samples, *seed, *refine, ws),
    }
}
