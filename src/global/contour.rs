//! Voronoi's boundary refinement (issue #17): the region's boundary bracketed on the edges of
//! the samples' Delaunay triangulation (the dual of their Voronoi cells), where the area error
//! of the cells' quadrature lives.
//!
//! 1. **The triangulation** ([`delaunator`]) of the samples, of points along the domain's
//!    edges (spaced like the samples, each evaluated by membership) and of a ring of points
//!    just outside the domain (infeasible by definition), so that every contour closes.
//! 2. **The crossings.** Each edge between a feasible and an infeasible point is bracketed as
//!    a SIP ray is ([`march`](mod@super::sip)): from the feasible end towards the other, its first
//!    guess where the two points' margins interpolate to zero, `lo` feasible and `hi` not, to
//!    [`BRACKET_EPSILON`], by one LP a step.
//! 3. **The loops** (marching triangles): a triangle with both labels holds one segment of
//!    the boundary, between its two crossings; chained from triangle to triangle across the
//!    crossed edges, the segments close into loops, oriented with the feasible side on the
//!    left (outer boundaries counter-clockwise, holes clockwise).
//! 4. **The chords.** A chord across a corner of the region cuts it off, one across a bend
//!    inwards leaves the set. Where the arc over a chord, estimated from the loop's turns at
//!    its ends, rises more than [`SAGITTA`], the boundary is bracketed once more along the
//!    chord's normal from its midpoint (from the feasible side), and the point inserted; at
//!    most [`CHORD_ROUNDS`] rounds. A loop that another's brackets swallowed (two pieces of
//!    one region that the samples did not connect) is dropped, so no area counts twice.
//!
//! The area is the sum of the loops' signed areas (holes subtract, islands add); the
//! region's polygon is the largest loop. `area_inner` and `area_outer` are the same sums
//! over the loops through the brackets' `lo` points (every vertex certified feasible) and
//! `hi` points. The boundary is piecewise linear between points that lie on it (to
//! `epsilon`), so the area error is that of the chords (second order in their length), not
//! the cells' (first order). Like the cells, the triangles bound what the samples resolve: a
//! feature between three feasible samples escapes them.
//!
//! The domain's edge points and the crossings are evaluated in parallel with rayon (each an
//! independent membership or bracket, on the caller's pool), and merged in their fixed order.

use super::sip::{march, Ctx};
use super::*;
use crate::geometry::simple::signed_area;
use rayon::prelude::*;

/// The bracket tolerance (m) of the crossings.
pub const BRACKET_EPSILON: f64 = 1e-4;
/// The arc height (m) over a chord, estimated from the loop's turns at its ends, above which
/// the chord is bracketed again at its midpoint.
pub const SAGITTA: f64 = 2.0 * BRACKET_EPSILON;
/// Rounds of chord brackets.
pub const CHORD_ROUNDS: usize = 4;

/// The refined region: its area, bounds and polygons, whether every bracket converged, and
/// the local configurations it evaluated.
pub(super) struct Contour {
    pub(super) area: f64,
    pub(super) bounds: Bounds,
    pub(super) region: SimplePolygon,
    pub(super) converged: bool,
    pub(super) evaluations: usize,
    /// The points along the domain's edges and what they found.
    pub(super) edge_samples: Vec<(Vec2, SampleOutcome)>,
}

/// Points along the domain's edges, about `spacing` apart (at most `cap` in all), each moved
/// `1e-7` m inwards, and as many moved `spacing` outwards along their edge's normal.
fn edge_points(domain: &ConvexPolygon, spacing: f64, cap: usize) -> (Vec<Vec2>, Vec<Vec2>) {
    let v = domain.vertices();
    let k = v.len();
    let perimeter: f64 = (0..k).map(|i| dist2(v[i], v[(i + 1) % k])).sum();
    let s = spacing.max(perimeter / cap.max(1) as f64);
    let (mut inside, mut ring) = (Vec::new(), Vec::new());
    for i in 0..k {
        let (a, b) = (v[i], v[(i + 1) % k]);
        let l = dist2(a, b);
        if l.is_nan() || l <= 0.0 {
            continue;
        }
        // Counter-clockwise vertices: the outward normal is the edge turned right.
        let n = [(b[1] - a[1]) / l, -(b[0] - a[0]) / l];
        let m = ((l / s).ceil() as usize).clamp(1, cap);
        for j in 0..=m {
            let p = add2(a, scale2(sub2(b, a), j as f64 / m as f64));
            if j < m && inside.len() < cap {
                inside.push(add2(p, scale2(n, -1e-7)));
            }
            ring.push(add2(p, scale2(n, s)));
        }
    }
    (inside, ring)
}

/// A point of the boundary: the bracket's middle and its feasible and infeasible ends.
pub type Bracketed = [Vec2; 3];
/// A loop's point and where its last feasible placement ended (`W`: a [`Warm`]).
pub type LoopPoint<W> = (Bracketed, Option<W>);
/// A chord's bracket: the point, whether it converged, where its placement ended.
pub type ChordPoint<W> = (Bracketed, bool, W);
/// A crossing's bracket: the point, whether it converged, its evaluations, where its last
/// feasible placement ended.
pub type Crossing<W> = (Bracketed, bool, usize, Option<W>);

/// A bracket along `a` (unit) from `p` (feasible, placed as `warm` ended) over at most `far`
/// (infeasible there), its first guess at `guess`: the point, converged, evaluations, and
/// where the last feasible placement ended.
#[allow(clippy::too_many_arguments)]
fn bracket(
    model: &RobotModel,
    spec: &ModelStanceSpec,
    kind: RegionKind,
    cfg: &RegionConfig,
    p: Vec2,
    a: Vec2,
    guess: f64,
    far: f64,
    warm: &Warm,
    ws: &mut RegionWorkspace,
) -> (Bracketed, bool, usize, Warm) {
    let sip = SipConfig {
        epsilon: BRACKET_EPSILON,
        max_iterations: super::trace::EDGE_ITERATIONS,
        ..SipConfig::default()
    };
    let ctx = Ctx {
        model,
        spec,
        kind,
        cfg,
        sip: &sip,
        c0: p,
    };
    let (ray, end) = march(&ctx, a, guess, far, warm, ws);
    let at = |s: f64| add2(p, scale2(a, s));
    (
        [ray.point, at(ray.lo), at(ray.hi)],
        ray.status == SipStatus::Converged,
        ray.iterations,
        end,
    )
}

/// A bracket on the chord from `x` to `y` of a loop (the feasible side on the left),
/// each with where its placement ended: from the chord's midpoint along the outward normal
/// over one chord length when the midpoint is feasible, else from half a chord inside
/// towards the midpoint. The evaluations, and the point (with whether it converged — not
/// when it reached the far end, which was not known infeasible — and where its last
/// placement ended), `None` when no feasible start was found.
fn chord_bracket(
    model: &RobotModel,
    spec: &ModelStanceSpec,
    kind: RegionKind,
    cfg: &RegionConfig,
    x: (Vec2, Option<&Warm>),
    y: (Vec2, Option<&Warm>),
    ws: &mut RegionWorkspace,
) -> (usize, Option<ChordPoint<Warm>>) {
    let Some(w) = x.1.or(y.1) else {
        return (0, None);
    };
    let chord = dist2(x.0, y.0);
    let d = scale2(sub2(y.0, x.0), 1.0 / chord);
    let nrm = [d[1], -d[0]];
    let m = scale2(add2(x.0, y.0), 0.5);
    let mut evals = 1;
    let (start, far, from) = match member_from(model, spec, kind, cfg, m, Some(w), ws) {
        (SampleOutcome::Feasible, Some(wm)) => (m, chord, wm),
        _ => {
            // The chord leaves the set: bracket from inside, towards the midpoint.
            let s = add2(m, scale2(nrm, -0.5 * chord));
            evals += 1;
            match member_from(model, spec, kind, cfg, s, Some(w), ws) {
                (SampleOutcome::Feasible, Some(ws1)) => (s, 0.5 * chord, ws1),
                _ => return (evals, None),
            }
        }
    };
    let (p, ok, e, end) = bracket(
        model,
        spec,
        kind,
        cfg,
        start,
        nrm,
        0.25 * chord,
        far,
        &from,
        ws,
    );
    let reached_far = start == m && dist2(p[1], start) >= far - 2.0 * BRACKET_EPSILON;
    (evals + e, Some((p, ok && !reached_far, end)))
}

/// The turn (rad, unsigned) at `b` of the path `a → b → c`.
fn turn(a: Vec2, b: Vec2, c: Vec2) -> f64 {
    let (u, v) = (sub2(b, a), sub2(c, b));
    (u[0] * v[1] - u[1] * v[0]).atan2(dot2(u, v)).abs()
}

/// Steps 1–4 of the module doc over the evaluated samples (`samples[k]` and what it found).
#[allow(clippy::too_many_arguments)]
pub(super) fn contour(
    model: &RobotModel,
    spec: &ModelStanceSpec,
    kind: RegionKind,
    cfg: &RegionConfig,
    domain: &ConvexPolygon,
    samples: &[Vec2],
    evaluated: &[super::sampled::Evaluated],
) -> Contour {
    let n = samples.len();
    // 1. The domain's edges, evaluated by membership (in parallel, merged in order), each
    // placement started from the nearest placed sample's.
    let spacing = (domain.area() / n.max(1) as f64).sqrt();
    let (extra, ring) = edge_points(domain, spacing, n.max(8));
    let placed: Vec<usize> = (0..n).filter(|&k| evaluated[k].warm.is_some()).collect();
    let extra_found: Vec<(SampleOutcome, Option<Warm>)> = extra
        .par_iter()
        .map_init(RegionWorkspace::new, |ws, p| {
            let near = placed
                .iter()
                .min_by(|&&a, &&b| dist2(samples[a], *p).total_cmp(&dist2(samples[b], *p)));
            let from = near.and_then(|&k| evaluated[k].warm.as_ref());
            member_from(model, spec, kind, cfg, *p, from, ws)
        })
        .collect();
    let points: Vec<Vec2> = samples.iter().chain(&extra).chain(&ring).copied().collect();
    let feasible: Vec<bool> = evaluated
        .iter()
        .map(|e| e.outcome == SampleOutcome::Feasible)
        .chain(
            extra_found
                .iter()
                .map(|(o, _)| *o == SampleOutcome::Feasible),
        )
        .chain(ring.iter().map(|_| false))
        .collect();
    let warm = |k: usize| match k.checked_sub(n) {
        None => evaluated[k].warm.as_ref(),
        Some(i) => extra_found.get(i).and_then(|f| f.1.as_ref()),
    };
    let margin = |k: usize| evaluated.get(k).and_then(|e| e.margin);
    let cross = |f: usize, i: usize, ws: &mut RegionWorkspace| -> Crossing<Warm> {
        let (p, q) = (points[f], points[i]);
        let len = dist2(p, q);
        let Some(w) = warm(f) else {
            // A feasible point was placed; should it not have been, the edge is uncertain.
            return ([scale2(add2(p, q), 0.5), p, q], false, 0, None);
        };
        let guess = match (margin(f), margin(i)) {
            (Some(mf), Some(mi)) if mf >= 0.0 && mi < 0.0 => len * mf / (mf - mi),
            _ => 0.5 * len,
        };
        let a = scale2(sub2(q, p), 1.0 / len);
        let (x, ok, evals, end) = bracket(model, spec, kind, cfg, p, a, guess, len, w, ws);
        (x, ok, evals, Some(end))
    };
    let (mut loops, mut converged, mut evaluations) = loops_of(&points, &feasible, cross);
    evaluations += extra.len();
    let (ok, evals) = refine_chords(&mut loops, |x, y, ws| {
        chord_bracket(model, spec, kind, cfg, x, y, ws)
    });
    converged &= ok;
    evaluations += evals;
    let (area, bounds, region) = areas(&loops);
    Contour {
        area,
        bounds,
        region,
        converged,
        evaluations,
        edge_samples: extra
            .into_iter()
            .zip(extra_found)
            .map(|(p, (o, _))| (p, o))
            .collect(),
    }
}

/// Steps 2 and 3 of the module doc over any membership: the loops of the boundary between
/// `points` labelled `feasible`, each crossing bracketed by `cross(feasible end, infeasible
/// end, workspace)` (in parallel, merged in edge order). Returns the loops, whether they all
/// closed and every crossing converged, and the evaluations.
pub(crate) fn loops_of<W: Clone + Send + Sync>(
    points: &[Vec2],
    feasible: &[bool],
    cross: impl Fn(usize, usize, &mut RegionWorkspace) -> Crossing<W> + Sync,
) -> (Vec<Vec<LoopPoint<W>>>, bool, usize) {
    let tri = delaunator::triangulate(
        &points
            .iter()
            .map(|p| delaunator::Point { x: p[0], y: p[1] })
            .collect::<Vec<_>>(),
    );
    // The mixed edges, once each (a half-edge and its twin share one crossing).
    let t = &tri.triangles;
    let mut slot = vec![usize::MAX; t.len()];
    let mut mixed: Vec<(usize, usize)> = Vec::new();
    for e in 0..t.len() {
        let (a, b) = (t[e], t[delaunator::next_halfedge(e)]);
        if feasible[a] == feasible[b] || slot[e] != usize::MAX {
            continue;
        }
        slot[e] = mixed.len();
        let twin = tri.halfedges[e];
        if twin != delaunator::EMPTY {
            slot[twin] = mixed.len();
        }
        mixed.push(if feasible[a] { (a, b) } else { (b, a) });
    }
    let crossings: Vec<Crossing<W>> = mixed
        .par_iter()
        .map_init(RegionWorkspace::new, |ws, &(f, i)| cross(f, i, ws))
        .collect();
    // In each triangle the segment runs from the crossing of the edge that leaves the
    // feasible side (counter-clockwise) to that of the edge that enters it.
    let mut succ = vec![usize::MAX; mixed.len()];
    for tr in 0..t.len() / 3 {
        let es = [3 * tr, 3 * tr + 1, 3 * tr + 2];
        let [a, b, c] = es.map(|e| points[t[e]]);
        let ccw = (b[0] - a[0]) * (c[1] - a[1]) - (b[1] - a[1]) * (c[0] - a[0]) > 0.0;
        let (mut exit, mut entry) = (None, None);
        for &e in &es {
            if slot[e] == usize::MAX {
                continue;
            }
            if feasible[t[e]] == ccw {
                exit = Some(slot[e]);
            } else {
                entry = Some(slot[e]);
            }
        }
        if let (Some(x), Some(y)) = (exit, entry) {
            succ[x] = y;
        }
    }
    let mut seen = vec![false; mixed.len()];
    let mut loops = Vec::new();
    let mut closed = true;
    for s0 in 0..mixed.len() {
        if seen[s0] {
            continue;
        }
        let mut lp = Vec::new();
        let mut s = s0;
        while !seen[s] {
            seen[s] = true;
            lp.push((crossings[s].0, crossings[s].3.clone()));
            s = succ[s];
            if s == usize::MAX {
                closed = false;
                break;
            }
        }
        closed &= s == s0;
        loops.push(lp);
    }
    let converged = closed && crossings.iter().all(|c| c.1);
    (loops, converged, crossings.iter().map(|c| c.2).sum())
}

/// Step 4 of the module doc: chords bracketed again by `chord(from, to, workspace)` (each
/// end with where its placement ended; the evaluations and the point, `None` for none), in
/// parallel rounds, the points inserted in loop order. Returns whether every bracket
/// converged, and the evaluations.
pub(crate) fn refine_chords<W: Clone + Send + Sync>(
    loops: &mut Vec<Vec<LoopPoint<W>>>,
    chord: impl Fn(
            (Vec2, Option<&W>),
            (Vec2, Option<&W>),
            &mut RegionWorkspace,
        ) -> (usize, Option<ChordPoint<W>>)
        + Sync,
) -> (bool, usize) {
    let (mut converged, mut evaluations) = (true, 0);
    for _ in 0..CHORD_ROUNDS {
        let mut jobs: Vec<(usize, usize)> = Vec::new();
        for (l, lp) in loops.iter().enumerate() {
            let k = lp.len();
            if k < 3 {
                continue;
            }
            let at = |i: usize| lp[i % k].0[0];
            let turns: Vec<f64> = (0..k)
                .map(|i| turn(at(i + k - 1), at(i), at(i + 1)))
                .collect();
            for i in 0..k {
                let chord = dist2(at(i), at(i + 1));
                // The arc's height over the chord, were the turns at its ends spread evenly.
                let sagitta = chord * (turns[i] + turns[(i + 1) % k]) / 8.0;
                if sagitta > SAGITTA && chord > 20.0 * BRACKET_EPSILON {
                    jobs.push((l, i));
                }
            }
        }
        if jobs.is_empty() {
            break;
        }
        let shared: &[Vec<LoopPoint<W>>] = loops;
        let found: Vec<(usize, Option<ChordPoint<W>>)> = jobs
            .par_iter()
            .map_init(RegionWorkspace::new, |ws, &(l, i)| {
                let lp = &shared[l];
                let (x, y) = (&lp[i], &lp[(i + 1) % lp.len()]);
                chord((x.0[0], x.1.as_ref()), (y.0[0], y.1.as_ref()), ws)
            })
            .collect();
        let mut inserts: Vec<Vec<(usize, LoopPoint<W>)>> = vec![Vec::new(); loops.len()];
        for (&(l, i), (evals, f)) in jobs.iter().zip(found) {
            evaluations += evals;
            if let Some((p, ok, end)) = f {
                converged &= ok;
                inserts[l].push((i, (p, Some(end))));
            }
        }
        for (lp, ins) in loops.iter_mut().zip(inserts) {
            if ins.is_empty() {
                continue;
            }
            let mut next = Vec::with_capacity(lp.len() + ins.len());
            let mut ins = ins.into_iter().peekable();
            for (i, v) in lp.drain(..).enumerate() {
                next.push(v);
                while let Some((_, p)) = ins.next_if(|(j, _)| *j == i) {
                    next.push(p);
                }
            }
            *lp = next;
        }
    }
    drop_swallowed(loops);
    (converged, evaluations)
}

/// Drops the loops that the chord brackets of another swallowed. Two loops of one region that
/// the samples did not connect (an arm's tip whose one feasible sample is cut off from the rest
/// by infeasible ones) both grow into the stretch between them, and their areas would count it
/// twice. A loop whose centroid has, from the other loops, a winding number it cannot have
/// (an outer loop inside the region, a hole outside it) while a larger loop of its sense holds
/// it is such a loop.
fn drop_swallowed<W>(loops: &mut Vec<Vec<LoopPoint<W>>>) {
    let polys: Vec<SimplePolygon> = loops
        .iter()
        .map(|lp| SimplePolygon::new(lp.iter().map(|b| b.0[0]).collect()))
        .collect();
    let signed: Vec<f64> = loops
        .iter()
        .map(|lp| signed_area(&lp.iter().map(|b| b.0[0]).collect::<Vec<_>>()))
        .collect();
    let keep: Vec<bool> = (0..loops.len())
        .map(|l| {
            let Some(p) = polys[l].centroid() else {
                return true;
            };
            let holders: Vec<usize> = (0..loops.len())
                .filter(|&m| m != l && polys[m].contains(p))
                .collect();
            let w: f64 = holders.iter().map(|&m| signed[m].signum()).sum();
            // Outside every region for an outer loop, inside one for a hole.
            let valid = if signed[l] > 0.0 { w < 0.5 } else { w > 0.5 };
            valid
                || !holders.iter().any(|&m| {
                    signed[m].signum() == signed[l].signum() && signed[m].abs() > signed[l].abs()
                })
        })
        .collect();
    let mut k = keep.iter();
    loops.retain(|_| *k.next().unwrap_or(&true));
}

/// The loops' summed signed areas through the brackets' middles, and the bounds through
/// their feasible and infeasible ends, with the largest loop's polygons.
pub fn areas<W>(loops: &[Vec<LoopPoint<W>>]) -> (f64, Bounds, SimplePolygon) {
    let version = |lp: &[LoopPoint<W>], which: usize| -> Vec<Vec2> {
        lp.iter().map(|(b, _)| b[which]).collect()
    };
    let sum = |which: usize| {
        loops
            .iter()
            .map(|lp| signed_area(&version(lp, which)))
            .sum::<f64>()
            .max(0.0)
    };
    let largest = loops
        .iter()
        .max_by(|a, b| signed_area(&version(a, 0)).total_cmp(&signed_area(&version(b, 0))));
    let polygon = |which: usize| {
        largest.map_or_else(SimplePolygon::default, |lp| {
            SimplePolygon::new(version(lp, which))
        })
    };
    let bounds = Bounds {
        inner: polygon(1),
        outer: polygon(2),
        area_inner: sum(1),
        area_outer: sum(2),
    };
    (sum(0), bounds, polygon(0))
}

#[cfg(test)]
mod tests {
    use super::*;

    // The region of the trace's test: a C (the annulus sector), a hole on it, an island.
    use crate::global::trace::tests::inside;

    /// Bisection from `p` (inside) towards `q` (outside) to `BRACKET_EPSILON`.
    fn bisect(p: Vec2, q: Vec2) -> Bracketed {
        let (mut lo, mut hi) = (p, q);
        while dist2(lo, hi) > BRACKET_EPSILON {
            let m = scale2(add2(lo, hi), 0.5);
            if inside(m) {
                lo = m;
            } else {
                hi = m;
            }
        }
        [scale2(add2(lo, hi), 0.5), lo, hi]
    }

    /// The loops over `n` seeded points of the box around the shapes (its border outside),
    /// with and without the chord brackets.
    fn run(n: usize, seed: u64, chords: bool) -> (f64, Bounds, usize) {
        let mut rng = crate::math::SplitMix64(seed);
        let mut points: Vec<Vec2> = (0..n)
            .map(|_| [rng.uniform(-2.0, 2.5), rng.uniform(-1.2, 1.2)])
            .collect();
        for k in 0..=20 {
            let t = k as f64 / 20.0;
            points.extend([
                [-2.0 + 4.5 * t, -1.2],
                [-2.0 + 4.5 * t, 1.2],
                [-2.0, -1.2 + 2.4 * t],
                [2.5, -1.2 + 2.4 * t],
            ]);
        }
        let feasible: Vec<bool> = points.iter().map(|p| inside(*p)).collect();
        let (mut loops, ok, _) = loops_of(&points, &feasible, |f, i, _| {
            (bisect(points[f], points[i]), true, 1, Some(()))
        });
        assert!(ok, "every loop closes");
        if chords {
            refine_chords(&mut loops, |x, y, _| {
                let chord = dist2(x.0, y.0);
                let d = scale2(sub2(y.0, x.0), 1.0 / chord);
                let nrm = [d[1], -d[0]];
                let m = scale2(add2(x.0, y.0), 0.5);
                let (start, far) = if inside(m) {
                    (m, chord)
                } else {
                    (add2(m, scale2(nrm, -0.5 * chord)), 0.5 * chord)
                };
                if !inside(start) || inside(add2(start, scale2(nrm, far))) {
                    return (1, None);
                }
                let p = bisect(start, add2(start, scale2(nrm, far)));
                (1, Some((p, true, ())))
            });
        }
        let (area, bounds, _) = areas(&loops);
        (area, bounds, loops.len())
    }

    #[test]
    fn loops_bound_a_region_with_a_hole_and_an_island() {
        use std::f64::consts::PI;
        let (c, hole, island) = ((PI - 0.4) * 0.75, PI * 0.05 * 0.05, PI * 0.2 * 0.2);
        let exact = c - hole + island;
        for seed in 0..3 {
            for n in [300, 1000, 3000] {
                let (plain, _, _) = run(n, seed, false);
                let (area, b, loops) = run(n, seed, true);
                // The C, its hole (subtracted) and the island; fewer samples may miss the
                // hole (a disc of radius 5 cm), never the others.
                let expected = match loops {
                    3 => exact,
                    2 => exact + hole,
                    _ => panic!("n {n} seed {seed}: {loops} loops"),
                };
                assert!(n < 3000 || loops == 3, "seed {seed}: the hole is missed");
                assert!(b.area_inner <= area && area <= b.area_outer);
                assert!(b.area_inner <= expected && expected <= b.area_outer + 2e-4 * exact);
                // Chords cut convex arcs and span concave ones; bracketed along their normals
                // they leave the right-angled corners of the C's opening (about `ε` each).
                let (e0, e1) = ((plain - expected) / exact, (area - expected) / exact);
                assert!(e1.abs() < 5e-4, "n {n} seed {seed}: {e1}");
                assert!(e1.abs() < e0.abs(), "n {n} seed {seed}: {e1} vs plain {e0}");
            }
        }
    }
}
