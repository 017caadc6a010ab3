//! Layer 5 (global) — may use: math, lp, geometry, feasibility, robot.
//!
//! The Sequential Iterative Projection (thesis Alg. 3). Along a direction `a` from the
//! default CoM `c₀`, `ĉ = c₀ + t a`; `e(t)` is the farthest point of the local region of the
//! configuration at `ĉ` on the same line (one LP), and `G`'s boundary on the ray is the fixed
//! point `t = e(t)`. The first step is Alg. 3's `t ← t + α (e − t)`; later steps take the
//! secant of `g(t) = e(t) − t` through the last two iterates (the local region moves slowly
//! with the trunk, so `g' ≈ −1` and the secant converges in a few steps), kept inside the
//! bracket `[t_feasible, t_infeasible)` and replaced by bisection when it leaves it. Where the
//! trunk cannot be placed (a foot out of reach) the kinematic limit is approached by
//! bisection the same way.

use super::{place_trunk, GlobalMethod, GlobalRegion, GlobalStatus};
use crate::feasibility::{ray_exit, RayExit, RegionConfig, RegionKind, RegionWorkspace};
use crate::geometry::ConvexPolygon;
use crate::math::*;
use crate::robot::stance::{build_stance, ModelStanceSpec, StanceOutcome};
use crate::robot::RobotModel;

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

/// SIP settings: `directions` (k, evenly spaced from +x), the first step's gain `alpha`,
/// tolerance `epsilon` (m), iteration cap per direction.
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
    /// Local configurations evaluated along this direction (the start included).
    pub iterations: usize,
    /// The last CoM estimate (the vertex when converged).
    pub point: Vec2,
}

/// `g(t) = e(t) − t` at the configuration with the CoM at `c0 + t a`: `Some(g)`, `g < 0` when
/// the CoM is outside its local region (`-∞` when the line misses it); `None` when the trunk
/// cannot be placed or the solver fails.
#[allow(clippy::too_many_arguments)]
fn gap(
    model: &RobotModel,
    spec: &ModelStanceSpec,
    kind: RegionKind,
    cfg: &RegionConfig,
    c0: Vec2,
    a: Vec2,
    t: f64,
    ws: &mut RegionWorkspace,
) -> Option<f64> {
    let ms = place_trunk(model, spec, add2(c0, scale2(a, t)))?;
    match ray_exit(&ms.stance, kind, c0, a, cfg, ws) {
        RayExit::Exit(e) => Some(e - t),
        RayExit::Miss => Some(f64::NEG_INFINITY),
        RayExit::Failed => None,
    }
}

/// The global region by SIP from the stance of `spec` (its trunk position gives the default
/// CoM).
pub fn sip(
    model: &RobotModel,
    spec: &ModelStanceSpec,
    kind: RegionKind,
    cfg: &RegionConfig,
    sip: &SipConfig,
    ws: &mut RegionWorkspace,
) -> GlobalRegion {
    let method = GlobalMethod::Sip(*sip);
    let start = match build_stance(model, spec) {
        StanceOutcome::Ready(ms) => [ms.com[0], ms.com[1]],
        StanceOutcome::IkFailed { .. } => {
            return GlobalRegion::failed(method, GlobalStatus::IkFailure)
        }
    };
    let mut evaluations = 0;
    let mut dirs = Vec::with_capacity(sip.directions);
    for k in 0..sip.directions {
        let a = unit_at(std::f64::consts::TAU * k as f64 / sip.directions as f64);
        let (status, iterations, t) = march(model, spec, kind, cfg, sip, start, a, ws);
        evaluations += iterations;
        dirs.push(SipDirection {
            direction: a,
            status,
            iterations,
            point: add2(start, scale2(a, t)),
        });
    }
    let pts: Vec<Vec2> = dirs
        .iter()
        .filter(|d| d.status == SipStatus::Converged)
        .map(|d| d.point)
        .collect();
    let polygon = ConvexPolygon::hull(&pts);
    let status = if pts.is_empty() {
        match dirs.first().map(|d| d.status) {
            Some(SipStatus::IkFailure) => GlobalStatus::IkFailure,
            Some(SipStatus::NotConverged) => GlobalStatus::NotConverged,
            _ => GlobalStatus::Empty,
        }
    } else if pts.len() < dirs.len() {
        GlobalStatus::NotConverged
    } else {
        GlobalStatus::Ok
    };
    GlobalRegion {
        status,
        area: polygon.area(),
        polygon,
        local_regions: evaluations,
        solves: evaluations,
        directions: dirs,
        ..GlobalRegion::failed(method, status)
    }
}

/// One direction: `(status, evaluations, t)`.
#[allow(clippy::too_many_arguments)]
fn march(
    model: &RobotModel,
    spec: &ModelStanceSpec,
    kind: RegionKind,
    cfg: &RegionConfig,
    sip: &SipConfig,
    c0: Vec2,
    a: Vec2,
    ws: &mut RegionWorkspace,
) -> (SipStatus, usize, f64) {
    let eps = sip.epsilon;
    let mut evals = 1;
    let mut g = match gap(model, spec, kind, cfg, c0, a, 0.0, ws) {
        None => return (SipStatus::IkFailure, evals, 0.0),
        Some(g) if g < 0.0 => return (SipStatus::Empty, evals, 0.0),
        Some(g) => g,
    };
    let mut t = 0.0;
    // Bracket: `lo` feasible (g ≥ 0), `hi` infeasible or unplaceable.
    let (mut lo, mut hi) = (0.0f64, f64::INFINITY);
    let mut prev: Option<(f64, f64)> = None;
    loop {
        if g.abs() < eps {
            return (SipStatus::Converged, evals, (t + g).min(hi));
        }
        if hi - lo < eps {
            return (SipStatus::Converged, evals, lo);
        }
        if evals >= sip.max_iterations {
            return (SipStatus::NotConverged, evals, t);
        }
        let mut next = match prev {
            Some((tp, gp)) if g.is_finite() && gp.is_finite() && (g - gp).abs() > 1e-14 => {
                t - g * (t - tp) / (g - gp)
            }
            _ if g.is_finite() => t + sip.alpha * g,
            _ => f64::NAN,
        };
        if !(next > lo && next < hi) {
            next = if hi.is_finite() {
                0.5 * (lo + hi)
            } else {
                t + sip.alpha * g.max(eps)
            };
        }
        evals += 1;
        match gap(model, spec, kind, cfg, c0, a, next, ws) {
            Some(gn) => {
                if gn >= 0.0 {
                    lo = lo.max(next);
                } else {
                    hi = hi.min(next);
                }
                prev = Some((t, g));
                t = next;
                g = gn;
            }
            None => {
                // Unplaceable (or a solver failure): treat as infeasible and bisect.
                hi = hi.min(next);
                prev = None;
                if !g.is_finite() || t >= hi {
                    t = lo;
                    g = f64::NAN;
                }
            }
        }
        if g.is_nan() {
            // No usable iterate: continue by bisection from the feasible side.
            g = f64::NEG_INFINITY;
            t = lo;
        }
    }
}
