//! Layer 5 (global) — may use: math, lp, geometry, feasibility, robot.
//!
//! Global regions (thesis §5-3-3, §5-3-4; SPEC §2.5): CoM positions at which the robot, with
//! its footholds fixed and its trunk moved horizontally (height and orientation fixed), can
//! hold its weight — every stance foot reachable within the joint limits and the CoM inside
//! its own local region.
//!
//! * [`place_trunk`] — the trunk position whose whole-body CoM lands on a given xy (fixed
//!   point iteration: the CoM moves with the trunk, the legs' share of it through IK);
//! * [`membership`] — is a CoM xy globally feasible, and by what margin;
//! * [`sip`] — the Sequential Iterative Projection (Alg. 3): along each of `k` directions from
//!   the default CoM, `ĉ ← ĉ + α (e − ĉ)` where `e` is the farthest point of the local region
//!   of the configuration at `ĉ` on the ray, until `‖e − ĉ‖ < ε`; the converged points are the
//!   vertices of `G`.

use crate::feasibility::{compute_region, RegionConfig, RegionKind, RegionStatus, RegionWorkspace};
use crate::geometry::ConvexPolygon;
use crate::math::*;
use crate::robot::stance::{build_stance, ModelStance, ModelStanceSpec, StanceOutcome};
use crate::robot::RobotModel;

/// CoM placement tolerance (m) and iteration cap of [`place_trunk`].
const PLACE_TOL: f64 = 1e-10;
const PLACE_MAX: usize = 50;

/// The stance with the trunk moved horizontally so that the whole-body CoM xy is `com`;
/// `None` when IK fails on the way or the iteration does not settle.
pub fn place_trunk(model: &RobotModel, spec: &ModelStanceSpec, com: Vec2) -> Option<ModelStance> {
    let mut s = spec.clone();
    for _ in 0..PLACE_MAX {
        let StanceOutcome::Ready(ms) = build_stance(model, &s) else {
            return None;
        };
        let err = sub2(com, [ms.com[0], ms.com[1]]);
        if norm2(err) < PLACE_TOL {
            return Some(ms);
        }
        s.trunk.position[0] += err[0];
        s.trunk.position[1] += err[1];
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

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum SipStatus {
    Converged,
    NotConverged,
    /// The trunk could not be placed (a foothold out of reach) at the start.
    IkFailure,
    /// The local region is empty, or the ray misses it, at the start.
    Empty,
}

impl SipStatus {
    pub fn name(self) -> &'static str {
        match self {
            SipStatus::Converged => "converged",
            SipStatus::NotConverged => "not_converged",
            SipStatus::IkFailure => "ik_failure",
            SipStatus::Empty => "empty",
        }
    }
}

/// SIP settings: `directions` (k), initial gain `alpha` (halved for a direction whenever its
/// distance stops shrinking), tolerance `epsilon` (m), iteration cap per direction.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SipConfig {
    pub directions: usize,
    pub alpha: f64,
    pub epsilon: f64,
    pub max_iterations: usize,
}

impl Default for SipConfig {
    fn default() -> Self {
        SipConfig {
            directions: 32,
            alpha: 0.7,
            epsilon: 1e-4,
            max_iterations: 100,
        }
    }
}

#[derive(Clone, Debug, PartialEq)]
pub struct SipDirection {
    pub direction: Vec2,
    pub status: SipStatus,
    pub iterations: usize,
    /// The last CoM estimate `ĉ` (the vertex when converged).
    pub point: Vec2,
}

#[derive(Clone, Debug, PartialEq)]
pub struct GlobalRegion {
    /// `converged` when every direction converged; otherwise the first failing status.
    pub status: SipStatus,
    pub polygon: ConvexPolygon,
    pub area: f64,
    /// Local regions computed, and LP/SOCP solves in all.
    pub local_regions: usize,
    pub solves: usize,
    pub directions: Vec<SipDirection>,
}

/// The farthest `t ≥ 0` with `c0 + t a` in the polygon (`None` when the ray misses it; `c0`
/// itself may lie outside).
fn ray_exit(p: &ConvexPolygon, c0: Vec2, a: Vec2) -> Option<f64> {
    if p.len() < 3 {
        return None;
    }
    let (mut lo, mut hi) = (f64::NEG_INFINITY, f64::INFINITY);
    for (n, b) in p.halfplanes() {
        let (na, slack) = (dot2(n, a), b - dot2(n, c0));
        if na.abs() < 1e-15 {
            if slack < 0.0 {
                return None;
            }
        } else if na > 0.0 {
            hi = hi.min(slack / na);
        } else {
            lo = lo.max(slack / na);
        }
    }
    (lo <= hi && hi.is_finite() && hi >= 0.0).then_some(hi)
}

/// The global region by SIP (Alg. 3) from the stance of `spec` (its trunk position gives the
/// default CoM; the trunk's height and orientation stay fixed).
pub fn sip(
    model: &RobotModel,
    spec: &ModelStanceSpec,
    kind: RegionKind,
    cfg: &RegionConfig,
    sip: &SipConfig,
    ws: &mut RegionWorkspace,
) -> GlobalRegion {
    let mut local_regions = 0;
    let mut solves = 0;
    let mut dirs = Vec::with_capacity(sip.directions);
    let (start, start_region) = match build_stance(model, spec) {
        StanceOutcome::Ready(ms) => {
            // Every ray starts at the default configuration: its local region is computed once.
            let r = compute_region(&ms.stance, kind, cfg, ws);
            local_regions += 1;
            solves += r.solves;
            ([ms.com[0], ms.com[1]], r.polygon)
        }
        StanceOutcome::IkFailed { .. } => {
            return GlobalRegion {
                status: SipStatus::IkFailure,
                polygon: ConvexPolygon::default(),
                area: 0.0,
                local_regions,
                solves,
                directions: dirs,
            }
        }
    };
    for k in 0..sip.directions {
        let a = unit_at(std::f64::consts::TAU * k as f64 / sip.directions as f64);
        let mut t = 0.0; // ĉ = start + t a
        let mut status = SipStatus::NotConverged;
        let mut it = 0;
        // The gain is halved whenever the distance fails to shrink (the local region moves
        // with the trunk, so a fixed gain can overshoot near a corner of the region).
        let mut alpha = sip.alpha;
        let mut last_d = f64::INFINITY;
        // Where the trunk could not be placed (a foot out of reach): the kinematic limit
        // along the ray, approached by bisection from the last placeable point.
        let mut t_ok = 0.0f64;
        let mut t_bad = f64::INFINITY;
        while it < sip.max_iterations {
            it += 1;
            let polygon = if it == 1 {
                start_region.clone()
            } else {
                let c = add2(start, scale2(a, t));
                let Some(ms) = place_trunk(model, spec, c) else {
                    t_bad = t_bad.min(t);
                    if t_bad - t_ok < sip.epsilon {
                        t = t_ok;
                        status = SipStatus::Converged;
                        break;
                    }
                    t = 0.5 * (t_ok + t_bad);
                    continue;
                };
                let r = compute_region(&ms.stance, kind, cfg, ws);
                local_regions += 1;
                solves += r.solves;
                r.polygon
            };
            let Some(te) = ray_exit(&polygon, start, a) else {
                status = if it == 1 {
                    SipStatus::Empty
                } else {
                    SipStatus::NotConverged
                };
                break;
            };
            if te >= t {
                t_ok = t_ok.max(t);
            }
            let d = (te - t).abs();
            if d < sip.epsilon {
                t = te.min(t_bad);
                status = SipStatus::Converged;
                break;
            }
            if t_bad - t_ok < sip.epsilon {
                t = t_ok;
                status = SipStatus::Converged;
                break;
            }
            if d >= last_d {
                alpha *= 0.5;
            }
            last_d = d;
            t += alpha * (te - t);
            if t >= t_bad {
                t = 0.5 * (t_ok + t_bad);
            }
        }
        dirs.push(SipDirection {
            direction: a,
            status,
            iterations: it,
            point: add2(start, scale2(a, t)),
        });
    }
    let pts: Vec<Vec2> = dirs
        .iter()
        .filter(|d| d.status == SipStatus::Converged)
        .map(|d| d.point)
        .collect();
    let polygon = ConvexPolygon::hull(&pts);
    let status = dirs
        .iter()
        .map(|d| d.status)
        .find(|s| *s != SipStatus::Converged)
        .unwrap_or(SipStatus::Converged);
    GlobalRegion {
        status,
        area: polygon.area(),
        polygon,
        local_regions,
        solves,
        directions: dirs,
    }
}
