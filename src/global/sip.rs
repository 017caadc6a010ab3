//! Layer 5 (global) — may use: math, lp, geometry, feasibility, robot.
//!
//! The Sequential Iterative Projection (thesis Alg. 3), adaptive and with bounds.
//!
//! * **Start.** The rays leave from a CoM that is globally feasible ([`super::start_point`]:
//!   the Chebyshev centre of the local region, a few membership steps from the default
//!   CoM), never from the raw default CoM, which may lie outside the region.
//! * **One ray.** Along a direction `a` from the start `c₀`, `ĉ = c₀ + t a`; `e(t)` is the
//!   farthest point of the local region of the configuration at `ĉ` on the same line (one
//!   LP, [`ray_exit`]), and the region's boundary on the ray is the fixed point `t = e(t)`.
//!   The march keeps a bracket `[lo, hi)`: `lo` feasible (`e(lo) ≥ lo`), `hi` infeasible
//!   (`e(hi) < hi`, the trunk cannot be placed, or the sampling domain's edge, beyond which
//!   nothing is feasible). Each step aims just across the root estimate — Alg. 3's
//!   `t + α (e − t)` from one point, the secant of `g(t) = e(t) − t` from two — so that the
//!   bracket closes from both sides; bisection where the estimate leaves it. The first
//!   guess comes from the local region at the start (initial rays) or from the chord of the
//!   neighbouring rays (added rays). A ray is converged when `hi − lo ≤ ε`.
//! * **Adaptive directions.** Between consecutive rays `k, k+1` (a wedge), the inner bound is
//!   the triangle `c₀, lo_k, lo_{k+1}` and the outer bound the wedge cut by the lines that
//!   bound the boundary arc there: the extensions of the neighbouring chords (through the
//!   infeasible points `hi`) where the arc bends outwards at both ends, the chord itself
//!   where it bends inwards at both ends, a cap over the chord an eighth as high as it is
//!   long where it changes (an inflection between the rays), and always the sampling
//!   domain. Near-collinear points (within the brackets' width) count as bending both ways,
//!   so a straight edge is bounded by its own line. Each round splits (a ray at the
//!   mid-angle) the widest wedges until the gap left is predicted below `area_rel × area`;
//!   where the arc may bend inwards, a point just inside the middle of the inner chord must be
//!   feasible (membership LP) and becomes an inner vertex, else the wedge is split; where the
//!   lines bound the arc, a point just beyond the outer bound at the mid-angle must not be
//!   feasible, else the wedge is split (a tip between concave arcs). Up to `max_directions`
//!   rays. Only the convexity or concavity of an arc between rays, and the cap, are assumed;
//!   the lattice tests check the bounds on four robots' regions. A ray's placements start
//!   where its neighbour's last one ended ([`Warm`]), in a fixed order.
//! * **Result.** The region is the polygon of the rays' boundary points (`(lo + hi)/2`, `lo`
//!   at a kinematic limit) in angular order, not their hull; the thesis's `G` (their convex hull) is kept
//!   alongside. Status `ok` only when every ray converged and the gap met the tolerance.

use super::{place_trunk_from, Bounds, GlobalMethod, GlobalRegion, GlobalStatus, Start, Warm};
use crate::feasibility::{
    is_feasible, ray_exit, RayExit, RegionConfig, RegionKind, RegionWorkspace,
};
use crate::geometry::{ConvexPolygon, SimplePolygon};
use crate::math::*;
use crate::robot::stance::ModelStanceSpec;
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

/// SIP settings: `directions` initial rays (evenly spaced from +x), the first step's gain
/// `alpha`, the bracket tolerance `epsilon` (m), the iteration cap per ray, and the adaptive
/// refinement: rays are added until the bounds' gap is at most `area_rel` of the area, up to
/// `max_directions` rays (`max_directions = directions`: the thesis's fixed directions).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SipConfig {
    pub directions: usize,
    pub alpha: f64,
    pub epsilon: f64,
    pub max_iterations: usize,
    pub area_rel: f64,
    pub max_directions: usize,
}

impl Default for SipConfig {
    fn default() -> Self {
        SipConfig {
            directions: 16,
            alpha: 1.0,
            epsilon: 1e-4,
            max_iterations: 100,
            area_rel: 0.005,
            max_directions: 256,
        }
    }
}

#[derive(Clone, Debug, PartialEq)]
pub struct SipDirection {
    pub direction: Vec2,
    pub status: SipStatus,
    /// Local configurations evaluated along this ray.
    pub iterations: usize,
    /// The boundary estimate, the middle of the bracket (the vertex of `G` when converged).
    pub point: Vec2,
    /// The bracket along the ray from the start: `lo` feasible, `hi` infeasible (m).
    pub lo: f64,
    pub hi: f64,
}

/// `g(t) = e(t) − t` at the configuration with the CoM at `c0 + t a`: `Some(g)`, `g < 0` when
/// the CoM is outside its local region (`-∞` when the line misses it); `None` when the trunk
/// cannot be placed or the solver fails. The placement starts where the ray's last one
/// ended (`warm`, updated).
fn gap(ctx: &Ctx, a: Vec2, t: f64, warm: &mut Warm, ws: &mut RegionWorkspace) -> Option<f64> {
    let (c0, kind, cfg) = (ctx.c0, ctx.kind, ctx.cfg);
    let (ms, end) = place_trunk_from(ctx.model, ctx.spec, add2(c0, scale2(a, t)), Some(warm))?;
    *warm = end;
    match ray_exit(&ms.stance, kind, c0, a, cfg, ws) {
        RayExit::Exit(e) => Some(e - t),
        RayExit::Miss => Some(f64::NEG_INFINITY),
        RayExit::Failed => None,
    }
}

/// The problem SIP works on, shared by its rays (the trace's edges: one per edge, `c0` its
/// feasible end).
pub(super) struct Ctx<'a> {
    pub(super) model: &'a RobotModel,
    pub(super) spec: &'a ModelStanceSpec,
    pub(super) kind: RegionKind,
    pub(super) cfg: &'a RegionConfig,
    pub(super) sip: &'a SipConfig,
    pub(super) c0: Vec2,
}

/// How far the ray `c0 + t a` stays inside `domain` (`∞` when the domain is degenerate).
fn domain_exit(domain: &ConvexPolygon, c0: Vec2, a: Vec2) -> f64 {
    if domain.len() < 3 {
        return f64::INFINITY;
    }
    domain
        .halfplanes()
        .iter()
        .filter_map(|(n, b)| {
            let s = dot2(*n, a);
            (s > 0.0).then(|| ((b - dot2(*n, c0)) / s).max(0.0))
        })
        .fold(f64::INFINITY, f64::min)
}

/// One ray: its bracket, from the first guess `guess` (m), `far` (m) known infeasible (SIP:
/// the domain's edge).
/// The ray's placements start from `warm` (a nearby placement's end); it returns where its
/// last feasible placement ended, for the rays and checks near it.
pub(super) fn march(
    ctx: &Ctx,
    a: Vec2,
    guess: f64,
    far: f64,
    warm: &Warm,
    ws: &mut RegionWorkspace,
) -> (SipDirection, Warm) {
    let (sip, eps) = (ctx.sip, ctx.sip.epsilon);
    let (mut lo, mut hi) = (0.0f64, far);
    let mut t = if guess.is_finite() && guess > 0.0 && guess < hi {
        guess
    } else if hi.is_finite() {
        0.5 * hi
    } else {
        eps
    };
    let mut prev: Option<(f64, f64)> = None;
    let mut evals = 0;
    let mut warm = warm.clone();
    let mut end = warm.clone();
    // Whether `hi` is where the trunk could not be placed (the kinematic limit).
    let mut unplaceable = false;
    let status = loop {
        if hi - lo <= eps {
            break SipStatus::Converged;
        }
        if evals >= sip.max_iterations {
            break SipStatus::NotConverged;
        }
        evals += 1;
        let g = gap(ctx, a, t, &mut warm, ws);
        let feasible = g.is_some_and(|g| g >= 0.0);
        if feasible {
            lo = lo.max(t);
            end = warm.clone();
        } else if t < hi {
            unplaceable = g.is_none();
            hi = hi.min(t);
        }
        let g = g.filter(|g| g.is_finite());
        // The root estimate: the secant through the last two finite gaps, else Alg. 3's step.
        let root = match (g, prev) {
            (Some(g), Some((tp, gp))) if (g - gp).abs() > 1e-14 => t - g * (t - tp) / (g - gp),
            (Some(g), _) => t + sip.alpha * g,
            _ => f64::NAN,
        };
        if let Some(g) = g {
            prev = Some((t, g));
        }
        // Aim a quarter tolerance across the root, so the next point lands on the other side.
        let mut next = root + if feasible { 0.25 * eps } else { -0.25 * eps };
        if !(next > lo && next < hi) {
            next = if hi.is_finite() {
                0.5 * (lo + hi)
            } else {
                lo + 2.0 * (lo - t).abs().max(eps)
            };
        }
        t = next;
    };
    // The middle of the bracket; at a kinematic limit its feasible end, so that the point
    // can be placed.
    let point = if hi.is_finite() && !unplaceable {
        0.5 * (lo + hi)
    } else {
        lo
    };
    (
        SipDirection {
            direction: a,
            status,
            iterations: evals,
            point: add2(ctx.c0, scale2(a, point)),
            lo,
            hi,
        },
        end,
    )
}

/// The height of the outer bound's cap over a chord with an inflection, per unit chord.
const CAP: f64 = 0.125;

/// The half-plane `n·x ≤ b` of the line through `p` and `q` that holds `c`; `None` when the
/// points coincide or `c` is on the line.
fn side_of(p: Vec2, q: Vec2, c: Vec2) -> Option<(Vec2, f64)> {
    let d = sub2(q, p);
    let mut n = [d[1], -d[0]];
    let l = norm2(n);
    if l.is_nan() || l <= 1e-15 {
        return None;
    }
    n = scale2(n, 1.0 / l);
    let mut b = dot2(n, p);
    let s = dot2(n, c) - b;
    if s.abs() < 1e-12 {
        return None;
    }
    if s > 0.0 {
        n = scale2(n, -1.0);
        b = -b;
    }
    Some((n, b))
}

/// The outer piece of wedge `k` (rays `k` and `k + 1`, cyclic): the wedge, cut by the
/// domain and by the lines that bound the arc (see the module doc); and whether the arc
/// bends outwards on both sides (both neighbouring chords' lines cut: the chord between the
/// rays lies inside the arc).
fn outer_piece(
    rays: &[SipDirection],
    k: usize,
    c0: Vec2,
    domain: &ConvexPolygon,
) -> (ConvexPolygon, bool) {
    let n = rays.len();
    let r = |i: usize| &rays[(i + n) % n];
    let q = |i: usize| {
        let d = r(i);
        let h = if d.hi.is_finite() { d.hi } else { d.lo };
        add2(c0, scale2(d.direction, h))
    };
    let (a0, a1) = (r(k).direction, r(k + 1).direction);
    // The wedge as a triangle reaching past the domain, cut by the domain.
    let far = 1.0
        + domain
            .vertices()
            .iter()
            .map(|v| dist2(*v, c0))
            .fold(0.0, f64::max);
    let far = far.max(r(k).hi.min(1e3)).max(r(k + 1).hi.min(1e3)) * 4.0;
    let mid = normalize2(add2(a0, a1), 1e-12).unwrap_or([-a0[1], a0[0]]);
    let mut piece = ConvexPolygon::hull(&[
        c0,
        add2(c0, scale2(a0, far)),
        add2(c0, scale2(mid, 2.0 * far)),
        add2(c0, scale2(a1, far)),
    ]);
    if domain.len() >= 3 {
        piece = piece.intersection(domain);
    }
    let (qk, qk1) = (q(k), q(k + 1));
    // Whether each neighbouring chord's line has the far ray's point on its inner side (up
    // to the brackets' width, so that a straight edge reads as both convex and concave),
    // shifted out to hold it.
    let width = (k as isize - 1..=k as isize + 2)
        .map(|i| {
            let d = r((i + n as isize) as usize);
            if d.hi.is_finite() {
                d.hi - d.lo
            } else {
                0.0
            }
        })
        .fold(0.0, f64::max);
    let tol = width + 1e-9;
    let lines: Vec<Option<(Vec2, f64)>> = if n >= 4 {
        [(q(k + n - 1), qk, qk1), (q(k + 2), qk1, qk)]
            .into_iter()
            .map(|(p0, p1, other)| {
                side_of(p0, p1, c0).and_then(|(nn, b)| {
                    let out = dot2(nn, other) - b;
                    (out <= tol).then_some((nn, b + out.max(0.0)))
                })
            })
            .collect()
    } else {
        vec![None, None]
    };
    let convex = lines.iter().all(|l| l.is_some());
    let chord = side_of(qk, qk1, c0);
    if convex {
        // The arc bends outwards at both ends: it lies inside both lines.
        for (nn, b) in lines.into_iter().flatten() {
            piece = piece.clip_halfplane(nn, b);
        }
    } else if lines.iter().all(|l| l.is_none()) {
        // Inwards at both ends: the arc lies inside the chord.
        if let Some((nn, b)) = chord {
            piece = piece.clip_halfplane(nn, b);
        }
    } else if let Some((nn, b)) = chord {
        // An inflection between the rays: a cap over the chord, an eighth as high as the
        // chord is long.
        piece = piece.clip_halfplane(nn, b + CAP * dist2(qk, qk1));
    }
    (piece, convex)
}

/// The certified inner-chord point of wedge `k`, where it needs one (the arc may bend
/// inwards) and one was found.
fn mid_of(
    mids: &[Option<Option<Vec2>>],
    pieces: &[(ConvexPolygon, bool)],
    k: usize,
) -> Option<Vec2> {
    if pieces[k].1 {
        None
    } else {
        mids[k].flatten()
    }
}

/// The inner bound's area in wedge `k`: the triangle `c0, lo_k, lo_{k+1}`, or the two
/// triangles through the certified point `mid`.
fn inner_area(rays: &[SipDirection], k: usize, c0: Vec2, mid: Option<Vec2>) -> f64 {
    let n = rays.len();
    let (p, q) = (&rays[k], &rays[(k + 1) % n]);
    let (pk, pq) = (
        sub2(add2(c0, scale2(p.direction, p.lo)), c0),
        sub2(add2(c0, scale2(q.direction, q.lo)), c0),
    );
    match mid {
        Some(m) => {
            let m = sub2(m, c0);
            0.5 * (cross2(pk, m) + cross2(m, pq))
        }
        None => 0.5 * cross2(pk, pq),
    }
}

/// The global region by SIP from the stance of `spec` (its trunk position gives the default
/// configuration and the first point of the start's search).
pub fn sip(
    model: &RobotModel,
    spec: &ModelStanceSpec,
    kind: RegionKind,
    cfg: &RegionConfig,
    sip: &SipConfig,
    ws: &mut RegionWorkspace,
) -> GlobalRegion {
    let method = GlobalMethod::Sip(*sip);
    let start = match GlobalRegion::start(model, spec, kind, cfg, method, ws) {
        Ok(s) => s,
        Err(failed) => return *failed,
    };
    let Start {
        center: c0,
        local,
        domain,
        warm,
        solves: start_solves,
    } = start;
    let ctx = Ctx {
        model,
        spec,
        kind,
        cfg,
        sip,
        c0,
    };
    // Initial rays, guessed from the local region at the start.
    // Each ray's last feasible placement (`ends`, beside `rays`) starts the checks and rays
    // next to it.
    let (mut rays, mut ends): (Vec<SipDirection>, Vec<Warm>) = (0..sip.directions)
        .map(|k| {
            let a = unit_at(std::f64::consts::TAU * k as f64 / sip.directions as f64);
            let guess = domain_exit(&local, c0, a);
            march(&ctx, a, guess, domain_exit(&domain, c0, a), &warm, ws)
        })
        .unzip();
    // Per wedge (from ray k to k + 1): where the arc may bend inwards, a certified point
    // just inside the middle of its inner chord (`Some(None)`: none was feasible).
    let mut mids: Vec<Option<Option<Vec2>>> = vec![None; rays.len()];
    // Per wedge whose neighbouring lines bound it: whether a point just beyond its outer
    // bound was feasible.
    let mut probed: Vec<Option<bool>> = vec![None; rays.len()];
    let mut checks = 0;
    let mut met = false;
    let mut inner_mids: Vec<Option<Vec2>> = vec![None; rays.len()];
    if rays.len() >= sip.max_directions {
        // The thesis's fixed directions: no refinement, no tolerance to meet.
        met = true;
    }
    while !met {
        let n = rays.len();
        let checked_before = checks;
        let estimate: f64 = (0..n)
            .map(|k| {
                let (p, q) = (&rays[k], &rays[(k + 1) % n]);
                0.5 * cross2(sub2(p.point, c0), sub2(q.point, c0))
            })
            .sum();
        let target = sip.area_rel * estimate.max(0.0);
        let share = target / n as f64;
        let pieces: Vec<(ConvexPolygon, bool)> =
            (0..n).map(|k| outer_piece(&rays, k, c0, &domain)).collect();
        let gaps: Vec<f64> = (0..n)
            .map(|k| pieces[k].0.area() - inner_area(&rays, k, c0, mid_of(&mids, &pieces, k)))
            .collect();
        let total: f64 = gaps.iter().sum();
        // The widest gaps first, until the gap left is predicted below 90 % of the target
        // (halving a wedge leaves about a quarter of its gap where the arc is smooth).
        let mut split: Vec<usize> = Vec::new();
        if total > target {
            let mut order: Vec<usize> = (0..n).collect();
            order.sort_by(|&i, &j| gaps[j].total_cmp(&gaps[i]).then(i.cmp(&j)));
            let mut left = total;
            for k in order {
                if left <= 0.9 * target {
                    break;
                }
                left -= 0.75 * gaps[k];
                split.push(k);
            }
        }
        // A failed check of an earlier round that was not split then (at the cap) still is.
        for k in 0..n {
            let failed = (!pieces[k].1 && mids[k] == Some(None)) || probed[k] == Some(true);
            if failed && !split.contains(&k) {
                split.push(k);
            }
        }
        // Where the arc may bend inwards, the inner chord does not hold by itself: a point
        // just inside its middle (pulled towards the start by what the wedge's share of the
        // tolerance allows) must be feasible, and becomes a vertex of the inner bound.
        for k in 0..n {
            if split.contains(&k) || pieces[k].1 || mids[k].is_some() {
                continue;
            }
            let (p, q) = (&rays[k], &rays[(k + 1) % n]);
            let (pk, pq) = (
                add2(c0, scale2(p.direction, p.lo)),
                add2(c0, scale2(q.direction, q.lo)),
            );
            let m0 = scale2(add2(pk, pq), 0.5);
            let back = sub2(c0, m0);
            let (len, reach) = (dist2(pk, pq), norm2(back));
            let pull = if len > 0.0 && reach > 0.0 {
                (0.5 * share / len).min(0.25 * reach)
            } else {
                0.0
            };
            let m = if reach > 0.0 {
                add2(m0, scale2(back, pull / reach))
            } else {
                m0
            };
            checks += 1;
            let ok = place_trunk_from(model, spec, m, Some(&ends[k]))
                .and_then(|(ms, _)| is_feasible(&ms.stance, kind, m, cfg, ws))
                .unwrap_or(false);
            mids[k] = Some(ok.then_some(m));
            if !ok {
                split.push(k);
            }
        }
        // Each wedge bounded by its neighbours' lines (the arc bends outwards) is probed
        // once, just beyond its outer bound on the mid-angle ray: a feasible point there (a
        // tip between concave arcs that the lines miss) splits the wedge.
        for k in 0..n {
            if split.contains(&k) || probed[k].is_some() || !pieces[k].1 {
                continue;
            }
            probed[k] = Some(false);
            let (p, q) = (&rays[k], &rays[(k + 1) % n]);
            let Some(a) = normalize2(add2(p.direction, q.direction), 1e-12) else {
                continue;
            };
            let r = domain_exit(&pieces[k].0, c0, a);
            if !(r.is_finite() && r < domain_exit(&domain, c0, a)) {
                continue;
            }
            let m = add2(c0, scale2(a, r + sip.epsilon));
            checks += 1;
            let feasible = place_trunk_from(model, spec, m, Some(&ends[k]))
                .and_then(|(ms, _)| is_feasible(&ms.stance, kind, m, cfg, ws))
                .unwrap_or(false);
            if feasible {
                probed[k] = Some(true);
                split.push(k);
            }
        }
        if split.is_empty() && checks == checked_before {
            met = total <= target;
            inner_mids = (0..n).map(|k| mid_of(&mids, &pieces, k)).collect();
            break;
        }
        if split.is_empty() {
            // New inner points changed the gaps: look again.
            continue;
        }
        if n >= sip.max_directions {
            inner_mids = (0..n).map(|k| mid_of(&mids, &pieces, k)).collect();
            break;
        }
        split.truncate(sip.max_directions - n);
        split.sort_unstable();
        // Insert the new rays from the last wedge back, so earlier indices stay put.
        for &k in split.iter().rev() {
            let (p, q) = (&rays[k], &rays[(k + 1) % n]);
            let a = normalize2(add2(p.direction, q.direction), 1e-12)
                .unwrap_or([-p.direction[1], p.direction[0]]);
            // The guess: where the ray meets the chord of the neighbouring boundary points.
            let (bp, bq) = (sub2(p.point, c0), sub2(q.point, c0));
            let den = cross2(a, sub2(bq, bp));
            let guess = if den.abs() > 1e-15 {
                cross2(bp, sub2(bq, bp)) / den
            } else {
                0.5 * (norm2(bp) + norm2(bq))
            };
            let far = domain_exit(&domain, c0, a);
            let (d, end) = march(&ctx, a, guess, far, &ends[k], ws);
            rays.insert(k + 1, d);
            ends.insert(k + 1, end);
            mids[k] = None;
            mids.insert(k + 1, None);
            probed[k] = None;
            probed.insert(k + 1, None);
        }
    }
    finish(
        method,
        c0,
        rays,
        &inner_mids,
        domain,
        met,
        start_solves + checks,
    )
}

/// The region, its hull and its bounds from the rays (in angular order).
fn finish(
    method: GlobalMethod,
    c0: Vec2,
    rays: Vec<SipDirection>,
    mids: &[Option<Vec2>],
    domain: ConvexPolygon,
    met: bool,
    solves: usize,
) -> GlobalRegion {
    let n = rays.len();
    let evaluations: usize = rays.iter().map(|d| d.iterations).sum();
    let converged: Vec<Vec2> = rays
        .iter()
        .filter(|d| d.status == SipStatus::Converged)
        .map(|d| d.point)
        .collect();
    let hull = ConvexPolygon::hull(&converged);
    let region = SimplePolygon::new(rays.iter().map(|d| d.point).collect());
    let mut inner_v = Vec::with_capacity(n + mids.len());
    for (d, m) in rays.iter().zip(mids) {
        inner_v.push(add2(c0, scale2(d.direction, d.lo)));
        inner_v.extend(*m);
    }
    let inner = SimplePolygon::new(inner_v);
    let area_inner = (0..n).map(|k| inner_area(&rays, k, c0, mids[k])).sum();
    let mut outer_v = Vec::new();
    let mut area_outer = 0.0;
    for k in 0..n {
        let (piece, _) = outer_piece(&rays, k, c0, &domain);
        area_outer += piece.area();
        let mut far: Vec<Vec2> = piece
            .vertices()
            .iter()
            .copied()
            .filter(|v| dist2(*v, c0) > 1e-12)
            .collect();
        let a0 = rays[k].direction;
        let angle = |v: &Vec2| {
            let d = sub2(*v, c0);
            cross2(a0, d).atan2(dot2(a0, d))
        };
        far.sort_by(|x, y| angle(x).total_cmp(&angle(y)));
        outer_v.extend(far);
    }
    let bounds = Bounds {
        area_inner,
        area_outer,
        inner,
        outer: SimplePolygon::new(outer_v),
    };
    let status = if converged.is_empty() {
        GlobalStatus::Empty
    } else if converged.len() < n || !met {
        GlobalStatus::NotConverged
    } else {
        GlobalStatus::Ok
    };
    GlobalRegion {
        method,
        status,
        area: region.area(),
        region,
        hull_area: hull.area(),
        hull,
        bounds,
        center: Some(c0),
        local_regions: evaluations,
        solves: solves + evaluations,
        directions: rays,
        samples: Vec::new(),
        counts: Default::default(),
        domain,
    }
}
