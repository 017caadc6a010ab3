//! Layer 6 (analysis) — the reachable region: the CoM positions where every stance foot stays
//! reachable within joint limits, the trunk free to translate at the task's height and
//! orientation, the footholds fixed, forces ignored (a kinematic bound that contains every
//! global region of the stance).
//!
//! By rays, like SIP: from the CoM of the default configuration, along `directions` rays, the
//! farthest CoM whose trunk can be placed (the whole-body CoM there, IK converged within the
//! joint limits for every stance limb) is found by doubling steps then bisection to
//! `epsilon`; every boundary point is certified reachable (it is the last reachable point of
//! its bracket). The region reported is the convex hull of the boundary points, which — like
//! the global regions — may claim points of a non-convex reachable set's dents.

use super::global::GlobalSettings;
use super::{check_global_work, resolve_method, InputError, Row};
use crate::bounds;
use crate::geometry::ConvexPolygon;
use crate::global::{place_trunk, GlobalMethod};
use crate::lp::Backend;
use crate::math::*;
use crate::robot::stance::{build_stance, ModelStanceSpec, StanceOutcome};
use crate::robot::RobotModel;

/// The rays' settings.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ReachSettings {
    pub directions: usize,
    /// Bisection tolerance along a ray (m).
    pub epsilon: f64,
    /// Trunk placements per ray, at most.
    pub max_iterations: usize,
}

/// The rays of a reachable region without `directions`.
pub(crate) const REACH_DIRECTIONS: usize = 32;

/// 32 rays and SIP's ray defaults: 1e-4 m, 100 placements.
impl Default for ReachSettings {
    fn default() -> Self {
        let d = crate::global::SipConfig::default();
        ReachSettings {
            directions: REACH_DIRECTIONS,
            epsilon: d.epsilon,
            max_iterations: d.max_iterations,
        }
    }
}

/// How far a ray looks (m): no leg reaches farther.
pub const MAX_REACH: f64 = 10.0;

impl ReachSettings {
    /// Validates the settings as written (`directions`, `epsilon`, `max_iterations`).
    pub fn resolve(
        directions: Option<usize>,
        epsilon: Option<f64>,
        max_iterations: Option<usize>,
    ) -> Result<ReachSettings, InputError> {
        // The rays take SIP's ray settings: one validation (and one work bound) for both.
        let rays = GlobalSettings {
            directions: Some(directions.unwrap_or(REACH_DIRECTIONS)),
            epsilon,
            max_iterations,
            ..GlobalSettings::default()
        };
        let sip = resolve_method("sip", &rays)?;
        check_global_work(&sip, 1)?;
        let GlobalMethod::Sip(c) = sip else {
            unreachable!("method \"sip\" resolves to SIP")
        };
        Ok(ReachSettings {
            directions: c.directions,
            epsilon: c.epsilon,
            max_iterations: c.max_iterations,
        })
    }

    pub fn describe(&self) -> String {
        format!(
            "rays: {} directions, epsilon {} m, at most {} trunk placements each",
            self.directions,
            bounds::show(self.epsilon),
            self.max_iterations
        )
    }
}

/// How one ray ended.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum RayStatus {
    /// Bracketed to `epsilon`.
    Converged,
    /// `max_iterations` placements first (the point is still reachable, just not the last).
    NotConverged,
    /// Reachable as far as [`MAX_REACH`]: the region is not bounded by reach that way.
    Unbounded,
}

impl RayStatus {
    pub fn name(self) -> &'static str {
        match self {
            RayStatus::Converged => "converged",
            RayStatus::NotConverged => "not_converged",
            RayStatus::Unbounded => "unbounded",
        }
    }
}

/// One ray: its direction, its last reachable point, placements and how it ended.
#[derive(Clone, Debug, PartialEq)]
pub struct Ray {
    pub direction: Vec2,
    pub point: Vec2,
    pub iterations: usize,
    pub status: RayStatus,
}

/// The reachable region of a stance.
#[derive(Clone, Debug, PartialEq)]
pub struct Reachable {
    /// `ok`, `not_converged` (a ray did not bracket), `unbounded` (a ray reached
    /// [`MAX_REACH`]), `ik_failure` (the default configuration is out of reach).
    pub status: &'static str,
    pub polygon: ConvexPolygon,
    pub rays: Vec<Ray>,
    /// Trunk placements tried.
    pub evaluations: usize,
}

/// The reachable region with `spec` as the default configuration.
pub fn reachable_region(
    model: &RobotModel,
    spec: &ModelStanceSpec,
    s: &ReachSettings,
) -> Reachable {
    let StanceOutcome::Ready(ms) = build_stance(model, spec) else {
        return Reachable {
            status: "ik_failure",
            polygon: ConvexPolygon::default(),
            rays: Vec::new(),
            evaluations: 1,
        };
    };
    let c0 = [ms.com[0], ms.com[1]];
    let mut evaluations = 1;
    let mut rays = Vec::with_capacity(s.directions);
    for k in 0..s.directions {
        let u = unit_at(std::f64::consts::TAU * k as f64 / s.directions as f64);
        let reachable = |t: f64| place_trunk(model, spec, add2(c0, scale2(u, t))).is_some();
        let (mut lo, mut hi) = (0.0, f64::INFINITY);
        let mut step = 0.05;
        let mut it = 0;
        // Doubling steps until unreachable, then bisection.
        let status = loop {
            if it >= s.max_iterations {
                break RayStatus::NotConverged;
            }
            if hi - lo < s.epsilon {
                break RayStatus::Converged;
            }
            let t = if hi.is_finite() {
                0.5 * (lo + hi)
            } else {
                (lo + step).min(MAX_REACH)
            };
            it += 1;
            if reachable(t) {
                lo = t;
                step *= 2.0;
                if !hi.is_finite() && t >= MAX_REACH {
                    break RayStatus::Unbounded;
                }
            } else {
                hi = t;
            }
        };
        evaluations += it;
        rays.push(Ray {
            direction: u,
            point: add2(c0, scale2(u, lo)),
            iterations: it,
            status,
        });
    }
    let polygon = ConvexPolygon::hull(&rays.iter().map(|r| r.point).collect::<Vec<_>>());
    let status = if rays.iter().any(|r| r.status == RayStatus::Unbounded) {
        "unbounded"
    } else if rays.iter().any(|r| r.status == RayStatus::NotConverged) {
        "not_converged"
    } else {
        "ok"
    };
    Reachable {
        status,
        polygon,
        rays,
        evaluations,
    }
}

/// The row of the reachable region of the task's stance; `com` is the default
/// configuration's CoM and mass (its margin in the region is reported).
pub fn row(
    model: &RobotModel,
    spec: &ModelStanceSpec,
    s: &ReachSettings,
    com: Option<([f64; 3], f64)>,
) -> Row {
    let r = reachable_region(model, spec, s);
    let ok = r
        .rays
        .iter()
        .filter(|x| x.status == RayStatus::Converged)
        .count();
    let detail = format!("rays: {ok} of {} converged", r.rays.len());
    // No LP chose this region: its Chebyshev disc is on the default backend.
    Row::of_polygon(
        r.status,
        detail,
        r.polygon,
        r.evaluations,
        com,
        Backend::default(),
    )
}

/// The settings of a reachable region, as written: the rays' count, tolerance and cap.
#[derive(Clone, Debug, Default, serde::Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ReachSpec {
    pub directions: Option<usize>,
    pub epsilon: Option<f64>,
    pub max_iterations: Option<usize>,
}

/// The kind: the CoM positions where every stance foot stays reachable within joint limits
/// (kinematics only).
pub(crate) const REACHABLE_REGION: super::registry::Kind = super::registry::Kind {
    name: "reachable_region",
    keys: super::registry::fields_of::<ReachSpec>,
    resolve: |v| {
        let s: ReachSpec = super::registry::typed(v)?;
        ReachSettings::resolve(s.directions, s.epsilon, s.max_iterations)
            .map(super::Analysis::Reachable)
    },
};
