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
//! * [`start_point`] — a feasible CoM well inside its own local region, where rays start;
//! * [`global_region`] with a [`GlobalMethod`], each reporting the region itself (a
//!   [`SimplePolygon`] that need not be convex), its convex hull (the thesis's `G`) and
//!   [`Bounds`] `area_inner ≤ area ≤ area_outer`:
//!   * [`sip()`] — the Sequential Iterative Projection (Alg. 3), adaptive: rays from the
//!     start, each a bracket on the boundary by one LP per step
//!     ([`crate::feasibility::ray_exit`]), rays added where the bounds' gap is wide or a
//!     membership check fails (see the [`sip`](mod@sip) module);
//!   * [`grid`] and [`voronoi`] ([`sampled`]) — local regions at a lattice of resolution `h`,
//!     or at `n` seeded samples, inside the sampling domain `Y_f` (the friction region, which
//!     does not depend on the configuration, cut to the box the limbs can reach); the area
//!     is the feasible samples' cells with the boundary edges moved to where the samples'
//!     margins interpolate to zero; the bounds are the cells whose neighbours all agree. A
//!     refined Voronoi (`refine > 0`) then brackets the boundary on the samples' Delaunay
//!     edges and chains the crossings into loops (see the [`contour`](mod@contour) module);
//!     Samples are evaluated in parallel (rayon's current pool) and merged in sample order,
//!     so the result does not depend on the thread count;
//!   * [`trace()`] — the boundary followed by membership on a lattice from the start, for
//!     regions that are not star-shaped (see the [`trace`](mod@trace) module);
//! * [`volume()`] — the region at a list of trunk heights, the volume of the true slices and
//!   its bounds (trapezoid rule), the convex hull of the stacked slices and its volume, with
//!   the heights where the region vanishes and why.

pub mod contour;
pub mod sampled;
pub mod sip;
pub mod trace;
pub mod volume;

pub use sampled::{grid, sampling_domain, voronoi, voronoi_cells, SampleOutcome};
pub use sip::{sip, SipConfig, SipDirection, SipStatus};
pub use trace::trace;
pub use volume::{volume, Slice, SliceStatus, Volume};

use crate::feasibility::{compute_region, RegionConfig, RegionKind, RegionStatus, RegionWorkspace};
use crate::geometry::{ConvexPolygon, SimplePolygon};
use crate::math::*;
use crate::robot::stance::{
    build_stance, build_stance_from, pose_com, ModelStance, ModelStanceSpec, StanceOutcome,
};
use crate::robot::RobotModel;

/// CoM placement tolerance (m) and iteration cap of [`place_trunk`].
const PLACE_TOL: f64 = 1e-9;
const PLACE_MAX: usize = 50;
/// Halvings of a Broyden step whose trunk position the IK cannot reach.
pub const PLACE_BACKTRACKS: usize = 8;

/// The stance with the trunk moved horizontally so that the whole-body CoM xy is `com`;
/// `None` when IK fails on the way or the iteration does not settle. See
/// [`place_trunk_from`].
pub fn place_trunk(model: &RobotModel, spec: &ModelStanceSpec, com: Vec2) -> Option<ModelStance> {
    place_trunk_from(model, spec, com, None).map(|(ms, _)| ms)
}

/// The longest CoM step (m) of [`place_trunk_from`]'s continuation.
pub const PLACE_STEP: f64 = 0.05;

/// Where a trunk placement starts: the trunk's xy minus the CoM's (`offset`), the limbs'
/// joint positions (`seeds`, IK's first guess) and Broyden's Jacobian (`jacobian`, of CoM xy
/// by trunk xy), as a nearby placement ended.
#[derive(Clone, Debug, PartialEq)]
pub struct Warm {
    pub offset: Vec2,
    pub seeds: Vec<Vec<f64>>,
    pub jacobian: [[f64; 2]; 2],
}

/// [`place_trunk`] from a nearby placement's end (`warm`; without it, `spec`'s trunk xy, the
/// default pose and the unit Jacobian, and where that fails, a walk from the default pose's
/// CoM in steps of [`PLACE_STEP`]), and the end of this one. The map from trunk xy to
/// CoM xy is the identity plus the limbs' small share, so Broyden's method converges in a
/// few steps, fewer from a warm start. The steps evaluate only the CoM, each IK started
/// from the step before (a redundant limb's from the default pose:
/// [`crate::robot::kinematics::limb_ik_from`]); a step to where IK fails is halved back
/// towards the last one that placed (at most [`PLACE_BACKTRACKS`] times). The stance is
/// built once, at the end, from the last step's joints (so its CoM is the last step's). The
/// result depends on `warm` only below the placement tolerance (the IK branch of a
/// non-redundant limb aside): callers pass warm starts in a fixed order.
pub fn place_trunk_from(
    model: &RobotModel,
    spec: &ModelStanceSpec,
    com: Vec2,
    warm: Option<&Warm>,
) -> Option<(ModelStance, Warm)> {
    if let Some(done) = place_once(model, spec, com, warm) {
        return Some(done);
    }
    if warm.is_some() {
        return None;
    }
    // From the default pose IK may fail for a far target that a nearby pose reaches: walk
    // the CoM there from the default pose's in steps of at most `PLACE_STEP`, each placement
    // starting where the last ended.
    let mut seeds: Vec<Vec<f64>> = model.limbs.iter().map(|l| l.default.clone()).collect();
    let c0 = pose_com(model, spec, &mut seeds)?;
    let c0 = [c0[0], c0[1]];
    let steps = (dist2(c0, com) / PLACE_STEP).ceil().min(100.0) as usize;
    let mut w: Option<Warm> = None;
    for i in 1..=steps {
        let c = add2(c0, scale2(sub2(com, c0), i as f64 / steps as f64));
        let (ms, next) = place_once(model, spec, c, w.as_ref())?;
        if i == steps {
            return Some((ms, next));
        }
        w = Some(next);
    }
    None
}

/// One Broyden placement (see [`place_trunk_from`]).
fn place_once(
    model: &RobotModel,
    spec: &ModelStanceSpec,
    com: Vec2,
    warm: Option<&Warm>,
) -> Option<(ModelStance, Warm)> {
    let mut s = spec.clone();
    let (mut seeds, mut b) = match warm {
        Some(w) => {
            s.trunk.position[0] = com[0] + w.offset[0];
            s.trunk.position[1] = com[1] + w.offset[1];
            (w.seeds.clone(), w.jacobian)
        }
        None => (
            model.limbs.iter().map(|l| l.default.clone()).collect(),
            [[1.0, 0.0], [0.0, 1.0]],
        ),
    };
    let mut prev: Option<(Vec2, Vec2)> = None;
    let mut backtracks = 0..PLACE_BACKTRACKS;
    for _ in 0..PLACE_MAX {
        let Some(c) = pose_com(model, &s, &mut seeds) else {
            // IK failed at this trunk position: back halfway towards the last one that
            // placed.
            let (pp, _) = prev?;
            backtracks.next()?;
            s.trunk.position[0] = 0.5 * (s.trunk.position[0] + pp[0]);
            s.trunk.position[1] = 0.5 * (s.trunk.position[1] + pp[1]);
            continue;
        };
        let p = [s.trunk.position[0], s.trunk.position[1]];
        let f = sub2([c[0], c[1]], com);
        if norm2(f) < PLACE_TOL {
            let ms = match build_stance_from(model, &s, Some(&seeds)) {
                StanceOutcome::Ready(ms) => ms,
                StanceOutcome::IkFailed { .. } => return None,
            };
            let end = Warm {
                offset: sub2(p, [ms.com[0], ms.com[1]]),
                seeds,
                jacobian: b,
            };
            return Some((ms, end));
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
        let step = if det.abs() > 0.2 && det.is_finite() {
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

/// One membership evaluation of a CoM xy `p` inside the domain, its placement started from
/// `from` (a nearby placement's end): the outcome (feasible, outside its local region,
/// unreachable, or failed) and, when the trunk was placed, where its placement ended. One LP.
pub(crate) fn member_from(
    model: &RobotModel,
    spec: &ModelStanceSpec,
    kind: RegionKind,
    cfg: &RegionConfig,
    p: Vec2,
    from: Option<&Warm>,
    ws: &mut RegionWorkspace,
) -> (SampleOutcome, Option<Warm>) {
    match place_trunk_from(model, spec, p, from) {
        None => (SampleOutcome::Unreachable, None),
        Some((ms, w)) => {
            let o = match crate::feasibility::is_feasible(&ms.stance, kind, p, cfg, ws) {
                Some(true) => SampleOutcome::Feasible,
                Some(false) => SampleOutcome::Outside,
                None => SampleOutcome::Failed,
            };
            (o, Some(w))
        }
    }
}

/// Steps of [`start_point`].
pub const START_STEPS: usize = 12;

/// Where SIP's rays start: a globally feasible CoM well inside its own local region.
#[derive(Clone, Debug)]
pub struct Start {
    pub center: Vec2,
    /// The local region of the configuration at `center`.
    pub local: ConvexPolygon,
    /// The sampling domain ([`sampling_domain`]): nothing outside it is feasible.
    pub domain: ConvexPolygon,
    /// The placement at `center`'s end: the first guess of later placements
    /// ([`place_trunk_from`]).
    pub warm: Warm,
    pub solves: usize,
}

/// A feasible start. From the default CoM, each step moves halfway to the Chebyshev centre
/// of the local region of the current configuration, until the CoM is inside its own local
/// region by `min(1 cm, half that region's inradius)` (checked on the region computed at
/// the CoM itself; at most [`START_STEPS`] steps). A default CoM well inside its region is
/// kept (rays from a comfortable pose), one outside it or near its edge is left. `Err((status,
/// solves))` when the default pose is out of reach (`ik_failure`) or no step lands inside
/// (`empty`).
pub fn start_point(
    model: &RobotModel,
    spec: &ModelStanceSpec,
    kind: RegionKind,
    cfg: &RegionConfig,
    ws: &mut RegionWorkspace,
) -> Result<Start, (GlobalStatus, usize)> {
    let Some((domain, mut solves)) = sampling_domain(model, spec, cfg, ws) else {
        return Err((GlobalStatus::IkFailure, 0));
    };
    let StanceOutcome::Ready(mut ms) = build_stance(model, spec) else {
        return Err((GlobalStatus::IkFailure, solves));
    };
    let mut c = [ms.com[0], ms.com[1]];
    let mut warm: Option<Warm> = None;
    for _ in 0..=START_STEPS {
        let r = compute_region(&ms.stance, kind, cfg, ws);
        solves += r.solves;
        if matches!(
            r.status,
            RegionStatus::Empty | RegionStatus::SolverError | RegionStatus::MaxSolves
        ) {
            break;
        }
        let Some(cheb) = r.polygon.chebyshev(cfg.backend) else {
            break;
        };
        solves += 1;
        let margin = r.polygon.signed_distance(c).unwrap_or(f64::NEG_INFINITY);
        if margin > 0.0 && margin >= (0.5 * cheb.radius).min(START_MARGIN) {
            let warm = match warm {
                Some(w) => w,
                None => Warm {
                    offset: sub2([spec.trunk.position[0], spec.trunk.position[1]], c),
                    seeds: ms.joint_positions.clone(),
                    jacobian: [[1.0, 0.0], [0.0, 1.0]],
                },
            };
            return Ok(Start {
                center: c,
                local: r.polygon,
                domain,
                warm,
                solves,
            });
        }
        if cheb.radius.is_nan() || cheb.radius <= 0.0 {
            break;
        }
        c = scale2(add2(c, cheb.center), 0.5);
        match place_trunk_from(model, spec, c, warm.as_ref()) {
            Some((next, w)) => {
                ms = next;
                warm = Some(w);
            }
            None => break,
        }
    }
    Err((GlobalStatus::Empty, solves))
}

/// The margin (m) a start needs at most ([`start_point`]).
pub(crate) const START_MARGIN: f64 = 0.01;

/// Certified bounds of a global region: `inner` (every vertex feasible) and `outer` (nothing
/// outside it feasible), with their areas, `area_inner ≤ area ≤ area_outer`. For SIP the
/// polygons are the bounds themselves; for grid and Voronoi the areas are sums of cells and
/// the polygons trace them from the centre, for plots.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Bounds {
    pub inner: SimplePolygon,
    pub outer: SimplePolygon,
    pub area_inner: f64,
    pub area_outer: f64,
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
    /// The boundary followed by membership on a lattice of spacing `resolution` (m) from the
    /// start, each crossing bracketed to `epsilon` (m) ([`trace()`]): for regions that are
    /// not star-shaped.
    Trace {
        resolution: f64,
        epsilon: f64,
    },
}

impl GlobalMethod {
    pub fn name(&self) -> &'static str {
        match self {
            GlobalMethod::Sip(_) => "sip",
            GlobalMethod::Grid { .. } => "grid",
            GlobalMethod::Voronoi { .. } => "voronoi",
            GlobalMethod::Trace { .. } => "trace",
        }
    }
}

/// The status of a whole global region.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum GlobalStatus {
    Ok,
    /// SIP: a ray did not converge (its point is left out of the hull), or the bounds' gap
    /// is above `area_rel` at `max_directions`. Trace: a crossing's bracket did not
    /// converge, the node budget ran out, or the walk left the domain without finding the
    /// start's boundary.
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

/// Per-outcome sample counts of the grid, Voronoi and trace methods.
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
    /// The region itself, which need not be convex: SIP's rays' boundary points in angular
    /// order; for grid and Voronoi the union of the feasible cells traced from the centre;
    /// for trace its crossings.
    pub region: SimplePolygon,
    /// The region's area (grid and Voronoi: the sum of the feasible cells' pieces).
    pub area: f64,
    /// The thesis's `G`: the convex hull (of SIP's converged points, or of the pieces).
    pub hull: ConvexPolygon,
    pub hull_area: f64,
    pub bounds: Bounds,
    /// The feasible point the region is traced from (SIP: the rays' start).
    pub center: Option<Vec2>,
    /// Local configurations evaluated: whole local regions for grid and Voronoi, ray LPs
    /// (the local region's boundary on the ray) for SIP.
    pub local_regions: usize,
    /// LP/SOCP solves in all.
    pub solves: usize,
    /// SIP only: one entry per ray, in angular order.
    pub directions: Vec<SipDirection>,
    /// Grid, Voronoi and trace only: every sample (trace: node) and its outcome, in sample
    /// order.
    pub samples: Vec<(Vec2, SampleOutcome)>,
    pub counts: SampleCounts,
    /// The sampling domain.
    pub domain: ConvexPolygon,
}

impl SampleCounts {
    /// Counts one outcome (not `total`).
    pub fn add(&mut self, o: SampleOutcome) {
        match o {
            SampleOutcome::Feasible => self.feasible += 1,
            SampleOutcome::Outside => self.outside += 1,
            SampleOutcome::Unreachable => self.unreachable += 1,
            SampleOutcome::Empty => self.empty += 1,
            SampleOutcome::Failed => self.failed += 1,
        }
    }
}

impl GlobalRegion {
    /// [`start_point`], or the failed region that says why there is none.
    fn start(
        model: &RobotModel,
        spec: &ModelStanceSpec,
        kind: RegionKind,
        cfg: &RegionConfig,
        method: GlobalMethod,
        ws: &mut RegionWorkspace,
    ) -> Result<Start, Box<GlobalRegion>> {
        start_point(model, spec, kind, cfg, ws).map_err(|(status, solves)| {
            Box::new(GlobalRegion {
                solves,
                ..GlobalRegion::failed(method, status)
            })
        })
    }

    fn failed(method: GlobalMethod, status: GlobalStatus) -> Self {
        GlobalRegion {
            method,
            status,
            region: SimplePolygon::default(),
            area: 0.0,
            hull: ConvexPolygon::default(),
            hull_area: 0.0,
            bounds: Bounds::default(),
            center: None,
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
        GlobalMethod::Trace {
            resolution,
            epsilon,
        } => trace(model, spec, kind, cfg, *resolution, *epsilon, ws),
    }
}
