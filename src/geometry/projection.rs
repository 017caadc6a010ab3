//! Layer 2 (geometry) — may use: math, bounds, lp, geometry.
//!
//! Iterative projection (Bretl & Lall; thesis Alg. 1 and 2) over any [`SupportOracle`].
//!
//! The oracle answers `argmax a·c` over the unknown convex set `Y` for a unit direction `a`.
//! The loop keeps the support points found so far in counter-clockwise order (the inner
//! polygon, `conv ⊆ Y`), and for each point the range of directions known to be supported by
//! it. Between two consecutive points the supporting lines of their outermost known
//! directions meet at an apex: the triangle (point, next point, apex) is the part of the outer
//! polygon (`Y ⊆ outer`) that the inner edge cuts off. Each step queries the normal of an
//! open edge — the next one counter-clockwise ([`RefineOrder::Sweep`], default) or the one
//! with the largest cap ([`RefineOrder::LargestCap`], thesis Alg. 1 step II); the answer is
//! either a new vertex (inserted between the two) or confirms the edge (the cap closes). The
//! loop stops when `area(outer) − area(inner)` is at most `max(abs, rel · area(outer))`, when
//! no cap's apex is farther than `distance` from its edge, when every cap is closed, or at
//! `max_solves`.
//!
//! Initial directions are fixed: [`INITIAL_DIRECTIONS`] unit vectors at angles
//! `0.5 + 2πk/3` rad — deterministic, and off the coordinate axes so that the symmetric
//! stances common in practice do not start on an edge normal.
//!
//! An oracle point equal to a known vertex (within `point_tol`) extends that vertex's range
//! of directions instead of being inserted, so the result has no near-duplicates; the final
//! hull drops points lying on an edge (an LP vertex can project to the middle of an edge of
//! `Y`).

use super::polygon::ConvexPolygon;
use crate::math::*;

/// Number of fixed initial directions.
pub const INITIAL_DIRECTIONS: usize = 3;
const INITIAL_ANGLE: f64 = 0.5;

/// The answer of a support oracle in one direction.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Support {
    /// A maximiser of `a·c` over the set.
    Point(Vec2),
    /// The set is empty.
    Empty,
    /// The oracle could not answer (solver failure).
    Failed,
}

/// `argmax a·c` over a convex set of the plane.
pub trait SupportOracle {
    fn support(&mut self, a: Vec2) -> Support;
}

/// Which open edge the projection refines next.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
pub enum RefineOrder {
    /// The next open edge counter-clockwise (default). Consecutive queries then have nearby
    /// directions, so a warm-started simplex needs about half the pivots; on polygonal sets
    /// the result is the same polygon.
    #[default]
    Sweep,
    /// The edge whose cap is largest (thesis Alg. 1 step II): the fastest area convergence
    /// per query.
    LargestCap,
}

/// How a region's program is projected.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
pub enum ProjectionMethod {
    /// The simplex's parametric objective sweep where the program is linear and the simplex
    /// solves it (the exact polygon, about one pivot per vertex), else the iterative
    /// projection (default).
    #[default]
    Parametric,
    /// Always the iterative projection (thesis Alg. 1–2), to its tolerances.
    Iterative,
}

impl ProjectionMethod {
    pub(crate) const NAMES: &'static str = "\"parametric\" or \"iterative\"";

    pub fn parse(name: &str) -> Option<Self> {
        match name {
            "parametric" => Some(ProjectionMethod::Parametric),
            "iterative" => Some(ProjectionMethod::Iterative),
            _ => None,
        }
    }

    pub fn name(self) -> &'static str {
        match self {
            ProjectionMethod::Parametric => "parametric",
            ProjectionMethod::Iterative => "iterative",
        }
    }
}

/// Stopping rule and tolerances of the projection.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ProjectionConfig {
    /// Absolute area gap (m²) at which the loop stops. Default 1e-6.
    pub area_abs: f64,
    /// Area gap relative to the outer area. Default 1e-6.
    pub area_rel: f64,
    /// Distance (m) at which the loop stops: when no cap's apex is farther than this from
    /// its inner edge, the inner polygon is within this Hausdorff distance of the set.
    /// Default 2e-5. Needed for curved boundaries (the friction cone), where the area gap
    /// shrinks only as 1/solves².
    pub distance: f64,
    /// Maximum number of oracle calls. Default 500.
    pub max_solves: usize,
    /// Points closer than this (m) are one; a support value within this of an edge's line
    /// confirms the edge. Default 1e-9 (the simplex is accurate to ~1e-12).
    pub point_tol: f64,
    pub order: RefineOrder,
    /// Read by the region callers that own a solver; [`project`] is always iterative.
    pub method: ProjectionMethod,
}

impl Default for ProjectionConfig {
    fn default() -> Self {
        ProjectionConfig {
            area_abs: 1e-6,
            area_rel: 1e-6,
            distance: 2e-5,
            max_solves: 500,
            point_tol: 1e-9,
            order: RefineOrder::Sweep,
            method: ProjectionMethod::Parametric,
        }
    }
}

impl ProjectionConfig {
    /// The default configuration with the given tolerances replaced, each checked: the area
    /// and distance tolerances are finite and ≥ 0, `max_solves` ≥ 3 (the initial
    /// directions). An error names the key (`area`, `area_rel`, `distance`, `max_solves`).
    pub(crate) fn with_tolerances(
        area: Option<f64>,
        area_rel: Option<f64>,
        distance: Option<f64>,
        max_solves: Option<usize>,
    ) -> Result<Self, (&'static str, String)> {
        let d = ProjectionConfig::default();
        let nonneg = |k: &'static str, v: Option<f64>, dflt: f64| match v {
            None => Ok(dflt),
            Some(x) if x.is_finite() && (0.0..=1e6).contains(&x) => Ok(x),
            Some(x) => Err((k, format!("{x}: give a non-negative number, at most 1e6"))),
        };
        let max_solves = max_solves.unwrap_or(d.max_solves);
        if !(INITIAL_DIRECTIONS..=crate::bounds::MAX_SOLVES).contains(&max_solves) {
            return Err((
                "max_solves",
                format!(
                    "{max_solves}: give {INITIAL_DIRECTIONS} (the initial directions) to {}",
                    crate::bounds::MAX_SOLVES
                ),
            ));
        }
        Ok(ProjectionConfig {
            area_abs: nonneg("area", area, d.area_abs)?,
            area_rel: nonneg("area_rel", area_rel, d.area_rel)?,
            distance: nonneg("distance", distance, d.distance)?,
            max_solves,
            ..d
        })
    }
}

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum ProjectionStatus {
    /// The area gap met the tolerance (or every edge was confirmed).
    Converged,
    /// `max_solves` reached first.
    MaxSolves,
    /// The first query reported an empty set.
    Empty,
    /// An oracle call failed; the polygons hold what was found before.
    Failed,
}

#[derive(Clone, Debug, PartialEq)]
pub struct Projection {
    pub status: ProjectionStatus,
    /// Conservative approximation: the hull of the support points (CCW).
    pub inner: ConvexPolygon,
    /// Outer approximation (CCW); empty when still unbounded (a cap with an open side).
    pub outer: ConvexPolygon,
    pub inner_area: f64,
    /// +∞ while some cap is unbounded.
    pub outer_area: f64,
    pub solves: usize,
}

#[derive(Clone, Copy, Debug)]
struct Vertex {
    p: Vec2,
    /// Clockwise-most and counter-clockwise-most directions known to be supported here.
    lo: Vec2,
    hi: Vec2,
}

#[derive(Clone, Copy, Debug)]
struct Cap {
    /// Area beyond the edge inside the outer polygon (+∞ when open).
    area: f64,
    /// Distance of the apex from the edge's line (+∞ when open): a bound on how far the
    /// true boundary can be from the inner polygon there.
    height: f64,
    apex: Option<Vec2>,
    /// The direction to query for this edge.
    query: Vec2,
}

/// Counter-clockwise angle from `a` to `b` in `[0, 2π)`.
fn ccw_angle(a: Vec2, b: Vec2) -> f64 {
    let t = cross2(a, b).atan2(dot2(a, b));
    if t < 0.0 {
        t + std::f64::consts::TAU
    } else {
        t
    }
}

fn rotate(a: Vec2, t: f64) -> Vec2 {
    let (s, c) = t.sin_cos();
    [c * a[0] - s * a[1], s * a[0] + c * a[1]]
}

/// Intersection of the lines `a1·x = b1` and `a2·x = b2`.
fn meet(a1: Vec2, b1: f64, a2: Vec2, b2: f64) -> Option<Vec2> {
    let det = cross2(a1, a2);
    if det.abs() < 1e-300 {
        return None;
    }
    Some([
        (b1 * a2[1] - b2 * a1[1]) / det,
        (a1[0] * b2 - a2[0] * b1) / det,
    ])
}

fn cap_of(v: &Vertex, w: &Vertex, single: bool, tol: f64) -> Cap {
    let gap = if single {
        // One vertex: the gap runs from hi all the way round to lo.
        let g = ccw_angle(v.hi, v.lo);
        if g == 0.0 {
            std::f64::consts::TAU
        } else {
            g
        }
    } else {
        ccw_angle(v.hi, w.lo)
    };
    let bisector = rotate(v.hi, 0.5 * gap);
    if gap <= 1e-12 {
        return Cap {
            area: 0.0,
            height: 0.0,
            apex: None,
            query: v.hi,
        };
    }
    if gap >= std::f64::consts::PI - 1e-12 {
        return Cap {
            area: f64::INFINITY,
            height: f64::INFINITY,
            apex: None,
            query: bisector,
        };
    }
    let apex = meet(v.hi, dot2(v.hi, v.p), w.lo, dot2(w.lo, w.p));
    let Some(apex) = apex else {
        return Cap {
            area: f64::INFINITY,
            height: f64::INFINITY,
            apex: None,
            query: bisector,
        };
    };
    let edge = sub2(w.p, v.p);
    let twice = cross2(sub2(apex, v.p), edge).max(0.0);
    let area = 0.5 * twice;
    let len = norm2(edge);
    let height = if len > tol {
        twice / len
    } else {
        dist2(apex, v.p)
    };
    // The edge normal, if it lies strictly inside the gap; else the bisector.
    let query = match normalize2(right_normal(edge), tol) {
        Some(nrm) if ccw_angle(v.hi, nrm) < gap && ccw_angle(v.hi, nrm) > 0.0 => nrm,
        _ => bisector,
    };
    Cap {
        area,
        height,
        apex: Some(apex),
        query,
    }
}

/// Runs the iterative projection of the set behind `oracle`.
pub fn project(oracle: &mut dyn SupportOracle, cfg: &ProjectionConfig) -> Projection {
    let tol = cfg.point_tol;
    let mut solves = 0usize;
    let mut verts: Vec<Vertex> = Vec::new();
    let mut status = ProjectionStatus::Converged;

    // Initial directions, CCW.
    for k in 0..INITIAL_DIRECTIONS {
        let a =
            unit_at(INITIAL_ANGLE + std::f64::consts::TAU * k as f64 / INITIAL_DIRECTIONS as f64);
        solves += 1;
        match oracle.support(a) {
            Support::Point(p) => match verts.last_mut() {
                Some(last) if dist2(last.p, p) <= tol => last.hi = a,
                _ => verts.push(Vertex { p, lo: a, hi: a }),
            },
            Support::Empty => {
                return finish(ProjectionStatus::Empty, Vec::new(), tol, solves);
            }
            Support::Failed => {
                status = ProjectionStatus::Failed;
                break;
            }
        }
    }
    if verts.len() >= 2 && dist2(verts[0].p, verts[verts.len() - 1].p) <= tol {
        let last = verts.pop().unwrap();
        verts[0].lo = last.lo;
    }
    if status == ProjectionStatus::Failed {
        return finish(status, verts, tol, solves);
    }

    let mut caps: Vec<Cap> = Vec::new();
    let cap_at = |verts: &[Vertex], i: usize| {
        let k = verts.len();
        cap_of(&verts[i], &verts[(i + 1) % k], k == 1, tol)
    };
    for i in 0..verts.len() {
        caps.push(cap_at(&verts, i));
    }
    let mut inner_area =
        ConvexPolygon::hull_with_tol(&verts.iter().map(|v| v.p).collect::<Vec<_>>(), tol).area();
    let mut cursor = 0usize;
    loop {
        let k = verts.len();
        let gap: f64 = caps.iter().map(|c| c.area).sum();
        let height = caps.iter().map(|c| c.height).fold(0.0, f64::max);
        let outer_area = inner_area + gap;
        if gap == 0.0
            || gap <= cfg.area_abs.max(cfg.area_rel * outer_area)
            || height <= cfg.distance
        {
            break;
        }
        if solves >= cfg.max_solves {
            status = ProjectionStatus::MaxSolves;
            break;
        }
        let e = match cfg.order {
            // The edge with the largest cap (first one on ties).
            RefineOrder::LargestCap => {
                let mut e = 0;
                for i in 1..k {
                    if caps[i].area > caps[e].area {
                        e = i;
                    }
                }
                e
            }
            // The next open edge counter-clockwise from the last one refined.
            RefineOrder::Sweep => (0..k)
                .map(|off| (cursor + off) % k)
                .find(|&i| caps[i].area > 0.0)
                .unwrap_or(0),
        };
        // After an insertion at e + 1, the sweep continues after the new vertex's first
        // edge, i.e. at the second half of the split edge.
        cursor = e + 1;
        let a = caps[e].query;
        solves += 1;
        let p = match oracle.support(a) {
            Support::Point(p) => p,
            Support::Empty | Support::Failed => {
                status = ProjectionStatus::Failed;
                break;
            }
        };
        let h = dot2(a, p);
        let j = (e + 1) % k;
        let on_v = dot2(a, verts[e].p) >= h - tol;
        let on_w = dot2(a, verts[j].p) >= h - tol;
        let mut inserted = false;
        if k == 1 {
            if on_v || dist2(p, verts[0].p) <= tol {
                verts[0].hi = a;
            } else {
                verts.push(Vertex { p, lo: a, hi: a });
                inserted = true;
            }
        } else if on_v || on_w {
            // The query direction is supported by a known vertex: the cap shrinks.
            if on_v {
                verts[e].hi = a;
            }
            if on_w {
                verts[j].lo = a;
            }
        } else if dist2(p, verts[e].p) <= tol {
            verts[e].hi = a;
        } else if dist2(p, verts[j].p) <= tol {
            verts[j].lo = a;
        } else {
            let (v, w) = (verts[e].p, verts[j].p);
            inner_area += 0.5 * cross2(sub2(w, v), sub2(p, v)).abs();
            verts.insert(e + 1, Vertex { p, lo: a, hi: a });
            inserted = true;
        }
        // Only the caps of the edges next to the changed vertices move.
        if inserted {
            caps.insert(e + 1, caps[e]);
        }
        let k = verts.len();
        if k <= 2 {
            caps.clear();
            for i in 0..k {
                caps.push(cap_at(&verts, i));
            }
        } else {
            caps[e] = cap_at(&verts, e);
            if inserted {
                caps[e + 1] = cap_at(&verts, e + 1);
            }
        }
    }
    finish_with_caps(status, verts, &caps, tol, solves)
}

fn finish(status: ProjectionStatus, verts: Vec<Vertex>, tol: f64, solves: usize) -> Projection {
    let k = verts.len();
    let caps: Vec<Cap> = (0..k)
        .map(|i| cap_of(&verts[i], &verts[(i + 1) % k], k == 1, tol))
        .collect();
    finish_with_caps(status, verts, &caps, tol, solves)
}

fn finish_with_caps(
    status: ProjectionStatus,
    verts: Vec<Vertex>,
    caps: &[Cap],
    tol: f64,
    solves: usize,
) -> Projection {
    let pts: Vec<Vec2> = verts.iter().map(|v| v.p).collect();
    let inner = ConvexPolygon::hull_with_tol(&pts, tol);
    let inner_area = inner.area();
    let open =
        verts.is_empty() || caps.len() != verts.len() || caps.iter().any(|c| c.area.is_infinite());
    let (outer, outer_area) = if open {
        (ConvexPolygon::default(), f64::INFINITY)
    } else {
        let mut o = Vec::with_capacity(2 * pts.len());
        for (v, c) in verts.iter().zip(caps) {
            o.push(v.p);
            if c.area > 0.0 {
                if let Some(apex) = c.apex {
                    o.push(apex);
                }
            }
        }
        let outer = ConvexPolygon::hull_with_tol(&o, tol);
        let a = outer.area().max(inner_area);
        (outer, a)
    };
    Projection {
        status,
        inner,
        outer,
        inner_area,
        outer_area,
        solves,
    }
}

/// Analytic oracles, for tests and benches of the projection itself.
pub mod oracles {
    use super::*;

    /// The support of a fixed convex polygon (its vertex maximising `a·x`, first on ties).
    pub struct PolygonOracle(pub Vec<Vec2>);
    impl SupportOracle for PolygonOracle {
        fn support(&mut self, a: Vec2) -> Support {
            let mut best = None::<(f64, Vec2)>;
            for p in &self.0 {
                let h = dot2(a, *p);
                if best.is_none_or(|(b, _)| h > b) {
                    best = Some((h, *p));
                }
            }
            best.map_or(Support::Empty, |(_, p)| Support::Point(p))
        }
    }

    /// The support of a disc.
    pub struct DiscOracle {
        pub center: Vec2,
        pub radius: f64,
    }
    impl SupportOracle for DiscOracle {
        fn support(&mut self, a: Vec2) -> Support {
            Support::Point(add2(self.center, scale2(a, self.radius)))
        }
    }
}

#[cfg(test)]
mod tests {
    use super::oracles::*;
    use super::*;

    #[test]
    fn recovers_a_polygon_exactly() {
        let sq = vec![[0.0, 0.0], [2.0, 0.0], [2.0, 1.0], [0.0, 1.0]];
        let r = project(&mut PolygonOracle(sq.clone()), &ProjectionConfig::default());
        assert_eq!(r.status, ProjectionStatus::Converged);
        assert_eq!(r.inner.vertices(), sq.as_slice());
        assert!((r.inner_area - 2.0).abs() < 1e-15);
        assert!((r.outer_area - 2.0).abs() < 1e-12);
    }

    #[test]
    fn point_and_segment_sets() {
        let r = project(
            &mut PolygonOracle(vec![[1.0, 1.0]]),
            &ProjectionConfig::default(),
        );
        assert_eq!(r.status, ProjectionStatus::Converged);
        assert_eq!(r.inner.vertices(), &[[1.0, 1.0]]);
        let r = project(
            &mut PolygonOracle(vec![[0.0, 0.0], [1.0, 0.5]]),
            &ProjectionConfig::default(),
        );
        assert_eq!(r.status, ProjectionStatus::Converged);
        assert_eq!(r.inner.len(), 2);
        assert_eq!(r.outer_area, 0.0);
    }

    #[test]
    fn disc_converges_to_tolerance() {
        let cfg = ProjectionConfig {
            area_abs: 1e-6,
            area_rel: 0.0,
            distance: 0.0,
            max_solves: 10_000,
            point_tol: 1e-12,
            order: RefineOrder::LargestCap,
            method: ProjectionMethod::Iterative,
        };
        let r = project(
            &mut DiscOracle {
                center: [0.3, -0.1],
                radius: 0.5,
            },
            &cfg,
        );
        assert_eq!(r.status, ProjectionStatus::Converged);
        let exact = std::f64::consts::PI * 0.25;
        assert!(r.inner_area <= exact && exact <= r.outer_area);
        assert!(r.outer_area - r.inner_area <= 1e-6);
    }
}
