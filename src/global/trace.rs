//! The global region traced by membership: its boundary followed on a lattice, for regions
//! that are not star-shaped (issue #17: a humanoid whose region is bounded by reach, with
//! parts that no ray from an interior point sees).
//!
//! The lattice of spacing `h` is anchored at the start ([`start_point`]): node `(i, j)` is
//! the CoM `c₀ + h (i, j)`. Nodes are evaluated only along the boundary, each placement
//! started from the neighbour that asked for it ([`place_trunk_from`]), so that the
//! configuration moves continuously along the boundary, and memoised:
//!
//! 1. **The first edge.** Walk east from `c₀` to the first node that is not feasible. If the
//!    loop traced from there turns clockwise or does not hold `c₀`, it is a hole's: the walk
//!    goes on to the next feasible-to-infeasible step (holes are not part of the result).
//! 2. **The loop.** The boundary of the 4-connected component of feasible nodes that holds
//!    `c₀`, followed counter-clockwise as directed edges `(f, d)`: node `f` is feasible, its
//!    neighbour `f + d` is not. With `t` the direction `d` turned left, `a = f + t` and
//!    `b = a + d`: if `a` is not feasible the boundary turns left (`(f, t)`); if `b` is
//!    feasible it turns right (`(b, −t)`); otherwise it goes straight (`(a, d)`). The loop ends
//!    on its first edge.
//! 3. **The crossing.** Each edge is bracketed as a SIP ray is ([`march`](mod@super::sip)): from
//!    `f` towards `f + d`, `lo` feasible and `hi` not, to `epsilon`, by one LP a step.
//!
//! The region is the polygon of the crossings (marching squares: a simple polygon); `inner`
//! is that of the `lo` points (each certified feasible) and `outer` that of the `hi` points.
//! Like the grid's cells, they bound what the lattice resolves: a feature thinner than `h`
//! between two nodes may escape both.

use super::sip::{march, Ctx};
use super::*;
use crate::geometry::simple::signed_area;
use std::collections::BTreeMap;

/// The most bracket steps of one lattice edge.
pub(super) const EDGE_ITERATIONS: usize = 50;

/// A lattice node `(i, j)` and a direction (a unit step).
pub type Node2 = (i64, i64);
/// A directed boundary edge: a feasible node and the direction of its infeasible neighbour.
pub type Edge = (Node2, Node2);

/// One evaluated lattice node: is it feasible, and where its placement ended (`None`: the
/// trunk could not be placed, or the node is outside the domain).
struct Node {
    feasible: bool,
    warm: Option<Warm>,
}

struct Tracer<'a> {
    model: &'a RobotModel,
    spec: &'a ModelStanceSpec,
    kind: RegionKind,
    cfg: &'a RegionConfig,
    c0: Vec2,
    h: f64,
    domain: &'a ConvexPolygon,
    nodes: BTreeMap<(i64, i64), Node>,
    samples: Vec<(Vec2, SampleOutcome)>,
    counts: SampleCounts,
    solves: usize,
    /// The node placed last: where a node asked for by one that was not placed starts.
    last: Node2,
}

impl Tracer<'_> {
    fn at(&self, n: (i64, i64)) -> Vec2 {
        add2(self.c0, [n.0 as f64 * self.h, n.1 as f64 * self.h])
    }

    /// The node `n`, evaluated the first time it is asked for, its placement started from
    /// that of `from` (the neighbour that asks; the last placement if `from` was not placed).
    /// `None` when the node budget is spent.
    fn node(&mut self, n: Node2, from: Node2, ws: &mut RegionWorkspace) -> Option<bool> {
        if let Some(v) = self.nodes.get(&n) {
            return Some(v.feasible);
        }
        if self.nodes.len() >= crate::bounds::MAX_SAMPLES {
            return None;
        }
        let p = self.at(n);
        let (outcome, warm) = if !self.domain.contains(p, 0.0) {
            (SampleOutcome::Outside, None)
        } else {
            let from = self.warm(from).or_else(|| self.warm(self.last));
            let (o, w) = member_from(self.model, self.spec, self.kind, self.cfg, p, from, ws);
            if w.is_some() {
                self.last = n;
                self.solves += 1;
            }
            (o, w)
        };
        self.counts.total += 1;
        self.counts.add(outcome);
        self.samples.push((p, outcome));
        let feasible = outcome == SampleOutcome::Feasible;
        self.nodes.insert(n, Node { feasible, warm });
        Some(feasible)
    }

    fn warm(&self, n: (i64, i64)) -> Option<&Warm> {
        self.nodes.get(&n).and_then(|v| v.warm.as_ref())
    }
}

/// Steps 1 and 2 of the module doc over any membership: `node(n, from)` says whether node
/// `n` is feasible (asked for by its neighbour `from`, evaluated before it; node `(0, 0)`
/// must be feasible), `None` when the budget is spent; `beyond(n)` says that nothing east
/// of node `n` is feasible (the walk east stops there). The loop around `(0, 0)` as directed
/// edges, counter-clockwise; `None` when there is none or the budget is spent.
pub(crate) fn boundary_loop(
    mut node: impl FnMut(Node2, Node2) -> Option<bool>,
    mut beyond: impl FnMut(Node2) -> bool,
) -> Option<Vec<Edge>> {
    let mut i = 0i64;
    loop {
        let next = node((i + 1, 0), (i, 0))?;
        if node((i, 0), (i, 0))? && !next {
            let edges = follow((i, 0), (1, 0), &mut node)?;
            // The loop around the start turns counter-clockwise and holds it; a hole's
            // turns clockwise.
            let corners: Vec<Vec2> = edges
                .iter()
                .map(|&(f, d)| [f.0 as f64 + 0.5 * d.0 as f64, f.1 as f64 + 0.5 * d.1 as f64])
                .collect();
            if signed_area(&corners) > 0.0 && SimplePolygon::new(corners).contains([0.0, 0.0]) {
                return Some(edges);
            }
        }
        if beyond((i + 1, 0)) {
            return None;
        }
        i += 1;
    }
}

/// The boundary loop from the directed edge `(f₀, d₀)` (`f₀` feasible, `f₀ + d₀` not), as
/// edges (step 2 of the module doc); `None` when the budget is spent.
fn follow(
    f0: Node2,
    d0: Node2,
    node: &mut impl FnMut(Node2, Node2) -> Option<bool>,
) -> Option<Vec<Edge>> {
    let mut edges = Vec::new();
    let (mut f, mut d) = (f0, d0);
    loop {
        edges.push((f, d));
        if edges.len() > 4 * crate::bounds::MAX_SAMPLES {
            return None;
        }
        let t = (-d.1, d.0);
        let a = (f.0 + t.0, f.1 + t.1);
        let b = (a.0 + d.0, a.1 + d.1);
        if !node(a, f)? {
            d = t;
        } else if node(b, a)? {
            f = b;
            d = (-t.0, -t.1);
        } else {
            f = a;
        }
        if (f, d) == (f0, d0) {
            return Some(edges);
        }
    }
}

/// The crossing polygons of a loop: the crossings, their `lo` and `hi` ends, and whether
/// every edge's bracket converged.
type Crossings = (Vec<Vec2>, Vec<Vec2>, Vec<Vec2>, bool, usize);

fn crossings(tr: &Tracer, edges: &[Edge], sip: &SipConfig, ws: &mut RegionWorkspace) -> Crossings {
    let (mut mid, mut lo, mut hi) = (Vec::new(), Vec::new(), Vec::new());
    let (mut ok, mut evals) = (true, 0);
    for &(f, d) in edges {
        let c0 = tr.at(f);
        let a = [d.0 as f64, d.1 as f64];
        let ctx = Ctx {
            model: tr.model,
            spec: tr.spec,
            kind: tr.kind,
            cfg: tr.cfg,
            sip,
            c0,
        };
        let warm = tr.warm(f).expect("a feasible node was placed");
        let (ray, _) = march(&ctx, a, 0.5 * tr.h, tr.h, warm, ws);
        ok &= ray.status == SipStatus::Converged;
        evals += ray.iterations;
        mid.push(ray.point);
        lo.push(add2(c0, scale2(a, ray.lo)));
        hi.push(add2(c0, scale2(a, ray.hi)));
    }
    (mid, lo, hi, ok, evals)
}

/// The global region traced by membership on a lattice of spacing `resolution` (m), each
/// crossing bracketed to `epsilon` (m). See the module doc.
pub fn trace(
    model: &RobotModel,
    spec: &ModelStanceSpec,
    kind: RegionKind,
    cfg: &RegionConfig,
    resolution: f64,
    epsilon: f64,
    ws: &mut RegionWorkspace,
) -> GlobalRegion {
    let method = GlobalMethod::Trace {
        resolution,
        epsilon,
    };
    let start = match GlobalRegion::start(model, spec, kind, cfg, method, ws) {
        Ok(s) => s,
        Err(failed) => return *failed,
    };
    if start.domain.len() < 3 {
        return GlobalRegion {
            solves: start.solves,
            ..GlobalRegion::failed(method, GlobalStatus::Empty)
        };
    }
    // No more than `MAX_SAMPLES` nodes are evaluated (then the status is `not_converged`).
    let h = resolution;
    let mut tr = Tracer {
        model,
        spec,
        kind,
        cfg,
        c0: start.center,
        h,
        domain: &start.domain,
        nodes: BTreeMap::new(),
        samples: Vec::new(),
        counts: SampleCounts::default(),
        solves: start.solves,
        last: (0, 0),
    };
    tr.nodes.insert(
        (0, 0),
        Node {
            feasible: true,
            warm: Some(start.warm.clone()),
        },
    );
    let sip = SipConfig {
        epsilon,
        max_iterations: EDGE_ITERATIONS,
        ..SipConfig::default()
    };
    let (c0, domain) = (tr.c0, tr.domain);
    let node_at = |n: Node2| add2(c0, [n.0 as f64 * h, n.1 as f64 * h]);
    let found = boundary_loop(
        |n, from| tr.node(n, from, ws),
        |n| !domain.contains(node_at(n), 0.0),
    );
    let Some(edges) = found else {
        let solves = tr.solves;
        return GlobalRegion {
            solves,
            center: Some(c0),
            counts: tr.counts,
            samples: tr.samples,
            domain: start.domain.clone(),
            ..GlobalRegion::failed(method, GlobalStatus::NotConverged)
        };
    };
    let (mid, lo_v, hi_v, ok, evals) = crossings(&tr, &edges, &sip, ws);
    let region = SimplePolygon::new(mid);
    let inner = SimplePolygon::new(lo_v);
    let outer = SimplePolygon::new(hi_v);
    let hull = ConvexPolygon::hull(region.vertices());
    GlobalRegion {
        method,
        status: if ok {
            GlobalStatus::Ok
        } else {
            GlobalStatus::NotConverged
        },
        area: region.area(),
        hull_area: hull.area(),
        hull,
        bounds: Bounds {
            area_inner: inner.area(),
            area_outer: outer.area(),
            inner,
            outer,
        },
        region,
        center: Some(c0),
        local_regions: tr.counts.total + evals,
        solves: tr.solves + evals,
        directions: Vec::new(),
        samples: tr.samples,
        counts: tr.counts,
        domain: start.domain.clone(),
    }
}

#[cfg(test)]
pub(super) mod tests {
    use super::*;
    use std::collections::HashMap;

    /// A C-shaped region, not star-shaped from any of its points: the annulus
    /// `0.5 ≤ |p − o| ≤ 1` around `o = (−0.75, 0)` without the sector `|angle − π| < 0.4`,
    /// minus a disc of radius 0.05 at `(0.1, 0)` (a hole on the walk east), plus an island
    /// disc at `(2, 0)` (also the contour's test region). Node `(i, j)` is the point
    /// `h (i, j)`.
    pub(in crate::global) fn inside(p: Vec2) -> bool {
        let q = sub2(p, [-0.75, 0.0]);
        let (r, a) = (norm2(q), q[1].atan2(q[0]));
        let c = (0.5..=1.0).contains(&r) && a.abs() < std::f64::consts::PI - 0.4;
        let hole = dist2(p, [0.1, 0.0]) < 0.05;
        let island = dist2(p, [2.0, 0.0]) < 0.2;
        (c && !hole) || island
    }

    /// The loop's crossings, each bracketed by bisection on the analytic membership.
    fn traced(h: f64) -> (SimplePolygon, usize) {
        let mut memo: HashMap<Node2, bool> = HashMap::new();
        let at = |n: Node2| [n.0 as f64 * h, n.1 as f64 * h];
        let edges = boundary_loop(
            |n, _| Some(*memo.entry(n).or_insert_with(|| inside(at(n)))),
            |n| at(n)[0] > 3.0,
        )
        .expect("a loop");
        let pts = edges
            .iter()
            .map(|&(f, d)| {
                let (a, dir) = (at(f), [d.0 as f64, d.1 as f64]);
                let (mut lo, mut hi) = (0.0, h);
                for _ in 0..40 {
                    let m = 0.5 * (lo + hi);
                    if inside(add2(a, scale2(dir, m))) {
                        lo = m;
                    } else {
                        hi = m;
                    }
                }
                add2(a, scale2(dir, 0.5 * (lo + hi)))
            })
            .collect();
        (SimplePolygon::new(pts), memo.len())
    }

    #[test]
    fn traces_a_region_that_is_not_star_shaped() {
        // The C without its hole (holes are not traced), without the island.
        let exact = (std::f64::consts::PI - 0.4) * (1.0 - 0.25);
        for h in [0.02, 0.01, 0.005] {
            let (poly, evaluated) = traced(h);
            let err = (poly.area() - exact).abs() / exact;
            // Chords of arcs of radius ≥ 0.5 cut ≤ h²/4 per unit length; the four corners of
            // the opening about h² each.
            assert!(
                err < 2.0 * h * h / exact + 1e-9,
                "h {h}: {} vs {exact}",
                poly.area()
            );
            assert!(poly.contains([0.0, 0.0]) && !poly.contains([2.0, 0.0]));
            assert!(!poly.contains([-0.75, 0.0]) && poly.contains([-0.75, 0.75]));
            // Only the nodes near the boundary (and the walk) are evaluated: far fewer than
            // the C's lattice.
            assert!(
                (evaluated as f64) < 0.3 * exact / (h * h),
                "h {h}: {evaluated}"
            );
        }
    }
}
