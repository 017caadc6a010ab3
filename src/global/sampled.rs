//! Layer 5 (global) — may use: math, bounds, lp, geometry, feasibility, robot, rayon.
//!
//! The grid (thesis §5-3-3) and Voronoi methods: local regions at samples of the sampling
//! domain, each globally feasible sample's local region clipped to its cell, `G` the convex
//! hull of the pieces.
//!
//! The sampling domain is `Y_f`, the friction region of the stance — with the footholds
//! fixed it does not depend on the configuration, and every local feasible region lies in
//! it — cut to the box of CoM positions the limbs can reach: for each stance limb the trunk
//! must lie within the limb's reach (the sum of its link offsets) of the foothold, and the
//! CoM lies within `|c₀ − p₀|` of the trunk plus what the limbs' masses can move it. The cut
//! only matters when `Y_f` is unbounded (bilateral contacts).

use super::contour::contour;
use super::{
    place_trunk_from, Bounds, GlobalMethod, GlobalRegion, GlobalStatus, SampleCounts, Warm,
};
use crate::feasibility::{compute_region, RegionConfig, RegionKind, RegionStatus, RegionWorkspace};
use crate::geometry::{trace_union, ConvexPolygon, SimplePolygon};
use crate::math::*;
use crate::robot::stance::{build_stance, ModelStanceSpec, StanceOutcome};
use crate::robot::RobotModel;
use rayon::prelude::*;

/// What one sample found.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum SampleOutcome {
    Feasible,
    Outside,
    Unreachable,
    Empty,
    Failed,
}

impl SampleOutcome {
    pub fn name(self) -> &'static str {
        match self {
            SampleOutcome::Feasible => "feasible",
            SampleOutcome::Outside => "outside",
            SampleOutcome::Unreachable => "unreachable",
            SampleOutcome::Empty => "empty",
            SampleOutcome::Failed => "failed",
        }
    }
}

/// The sampling domain (see the module doc) and the solves it took; `None` when the trunk
/// cannot be placed at its default position.
pub fn sampling_domain(
    model: &RobotModel,
    spec: &ModelStanceSpec,
    cfg: &RegionConfig,
    ws: &mut RegionWorkspace,
) -> Option<(ConvexPolygon, usize)> {
    let StanceOutcome::Ready(ms) = build_stance(model, spec) else {
        return None;
    };
    let yf = compute_region(&ms.stance, RegionKind::Friction, cfg, ws);
    let r = spec.trunk.rotation();
    let p0 = [spec.trunk.position[0], spec.trunk.position[1]];
    let total = model.mass();
    let mut shift = dist2([ms.com[0], ms.com[1]], p0);
    let (mut lo, mut hi) = ([f64::NEG_INFINITY; 2], [f64::INFINITY; 2]);
    for (li, l) in model.limbs.iter().enumerate() {
        let reach = l.reach();
        let limb_mass: f64 = l.joints.iter().map(|j| j.mass).sum();
        shift += 2.0 * reach * limb_mass / total;
        for c in spec.contacts.iter().filter(|c| c.limb == li) {
            let root = r * l.joints[0].placement.translation.vector;
            for k in 0..2 {
                lo[k] = lo[k].max(c.position[k] - root[k] - reach);
                hi[k] = hi[k].min(c.position[k] - root[k] + reach);
            }
        }
    }
    if !(lo[0] <= hi[0] && lo[1] <= hi[1] && lo[0].is_finite()) {
        return Some((ConvexPolygon::default(), yf.solves));
    }
    let reach_box = ConvexPolygon::rectangle(
        [lo[0] - shift, lo[1] - shift],
        [hi[0] + shift, hi[1] + shift],
    );
    Some((yf.polygon.intersection(&reach_box), yf.solves))
}

/// What one sample found: its outcome, its local region when feasible, its solves, its
/// margin in its own local region (negative outside; `None` without a local region) and where
/// its placement ended (`None` when the trunk could not be placed).
pub(super) struct Evaluated {
    pub(super) outcome: SampleOutcome,
    pub(super) region: Option<ConvexPolygon>,
    pub(super) solves: usize,
    pub(super) margin: Option<f64>,
    pub(super) warm: Option<Warm>,
}

fn evaluate(
    model: &RobotModel,
    spec: &ModelStanceSpec,
    kind: RegionKind,
    cfg: &RegionConfig,
    c: Vec2,
    from: Option<&Warm>,
    ws: &mut RegionWorkspace,
) -> Evaluated {
    let mut e = Evaluated {
        outcome: SampleOutcome::Unreachable,
        region: None,
        solves: 0,
        margin: None,
        warm: None,
    };
    let placed = place_trunk_from(model, spec, c, from)
        .or_else(|| from.and_then(|_| place_trunk_from(model, spec, c, None)));
    let Some((ms, warm)) = placed else {
        return e;
    };
    e.warm = Some(warm);
    let r = compute_region(&ms.stance, kind, cfg, ws);
    e.solves = r.solves;
    match r.status {
        RegionStatus::Empty => e.outcome = SampleOutcome::Empty,
        RegionStatus::SolverError | RegionStatus::MaxSolves => e.outcome = SampleOutcome::Failed,
        _ => {
            e.margin = r.polygon.signed_distance(c);
            if e.margin.is_some_and(|d| d >= -1e-9) {
                e.outcome = SampleOutcome::Feasible;
                e.region = Some(r.polygon);
            } else {
                e.outcome = SampleOutcome::Outside;
            }
        }
    }
    e
}

/// Every sample evaluated in parallel (rayon's current pool, one workspace per thread),
/// results in sample order. Each placement starts from that of the nearest of the `earlier`
/// samples that was placed (from the default pose if there is none, or if that fails), so
/// the result does not depend on the thread count.
fn evaluate_all(
    model: &RobotModel,
    spec: &ModelStanceSpec,
    kind: RegionKind,
    cfg: &RegionConfig,
    samples: &[Vec2],
    earlier: (&[Vec2], &[Evaluated]),
) -> Vec<Evaluated> {
    let placed: Vec<(Vec2, &Warm)> = earlier
        .0
        .iter()
        .zip(earlier.1)
        .filter_map(|(p, e)| e.warm.as_ref().map(|w| (*p, w)))
        .collect();
    samples
        .par_iter()
        .map_init(RegionWorkspace::new, |ws, c| {
            let from = placed
                .iter()
                .min_by(|a, b| dist2(a.0, *c).total_cmp(&dist2(b.0, *c)))
                .map(|(_, w)| *w);
            evaluate(model, spec, kind, cfg, *c, from, ws)
        })
        .collect()
}

/// The region from evaluated samples, their cells (one per sample), each cell's neighbours
/// and whether it touches the domain's edge (or lacks a neighbour there).
///
/// The area is the feasible samples' cells' (a quadrature of the region's indicator), with
/// each edge between a feasible and an infeasible sample moved from the bisector to where
/// the samples' margins (each CoM's signed distance to its own local region, a continuous
/// function that vanishes on the boundary) interpolate to zero. A
/// feasible sample whose neighbours are all feasible (and not at the edge) is an interior
/// cell, in the inner bound; the outer bound adds the other feasible samples' cells, the
/// cells of infeasible samples with a feasible neighbour, and `extra_outer` (cells without
/// a sample that border a feasible one). The hull (the thesis's `G`) is of the feasible
/// samples' local regions clipped to their cells.
#[allow(clippy::too_many_arguments)]
fn assemble(
    method: GlobalMethod,
    domain: ConvexPolygon,
    domain_solves: usize,
    samples: Vec<Vec2>,
    results: &[Evaluated],
    cells: &[ConvexPolygon],
    adjacency: &[Vec<(usize, f64)>],
    edge: &[bool],
    extra_outer: Vec<ConvexPolygon>,
) -> GlobalRegion {
    let mut counts = SampleCounts {
        total: samples.len(),
        ..Default::default()
    };
    let mut solves = domain_solves;
    let mut local_regions = 0;
    let mut pts = Vec::new();
    let feasible: Vec<bool> = results
        .iter()
        .map(|r| r.outcome == SampleOutcome::Feasible)
        .collect();
    let (mut area, mut inner, mut outer) = (0.0, 0.0, 0.0);
    let (mut inner_cells, mut outer_cells, mut pieces) = (Vec::new(), Vec::new(), Vec::new());
    for (i, (e, cell)) in results.iter().zip(cells).enumerate() {
        let (o, region) = (&e.outcome, &e.region);
        solves += e.solves;
        if *o != SampleOutcome::Unreachable {
            local_regions += 1;
        }
        counts.add(*o);
        let all = adjacency[i].iter().all(|&(j, _)| feasible[j]) && !edge[i];
        let any = adjacency[i].iter().any(|&(j, _)| feasible[j]);
        // The boundary between this feasible sample and each infeasible neighbour.
        if let (true, Some(mi)) = (feasible[i], results[i].margin) {
            for &(j, len) in &adjacency[i] {
                if let (false, Some(mj)) = (feasible[j], results[j].margin) {
                    if mi - mj > 0.0 && len > 0.0 {
                        let t = (mi / (mi - mj)).clamp(0.0, 1.0);
                        area += (t - 0.5) * len * dist2(samples[i], samples[j]);
                    }
                }
            }
        }
        if let Some(r) = region {
            pts.extend_from_slice(r.intersection(cell).vertices());
            area += cell.area();
            outer += cell.area();
            outer_cells.push(cell.clone());
            pieces.push(cell.clone());
            if all {
                inner += cell.area();
                inner_cells.push(cell.clone());
            }
        } else if any {
            outer += cell.area();
            outer_cells.push(cell.clone());
        }
    }
    for cell in extra_outer {
        outer += cell.area();
        outer_cells.push(cell);
    }
    let hull = ConvexPolygon::hull(&pts);
    let status = if counts.feasible == 0 {
        GlobalStatus::Empty
    } else {
        GlobalStatus::Ok
    };
    // Traced from the feasible sample nearest the feasible samples' mean.
    let fs: Vec<Vec2> = samples
        .iter()
        .zip(&feasible)
        .filter(|(_, f)| **f)
        .map(|(c, _)| *c)
        .collect();
    let center = (!fs.is_empty()).then(|| {
        let m = scale2(
            fs.iter().fold([0.0, 0.0], |acc, c| add2(acc, *c)),
            1.0 / fs.len() as f64,
        );
        *fs.iter()
            .min_by(|a, b| dist2(**a, m).total_cmp(&dist2(**b, m)))
            .unwrap()
    });
    let trace = |cells: &[ConvexPolygon]| {
        center.map_or_else(SimplePolygon::default, |c| {
            trace_union(c, cells, TRACE_RAYS)
        })
    };
    GlobalRegion {
        method,
        status,
        region: trace(&pieces),
        area,
        hull_area: hull.area(),
        hull,
        bounds: Bounds {
            inner: trace(&inner_cells),
            outer: trace(&outer_cells),
            area_inner: inner,
            area_outer: outer,
        },
        center,
        local_regions,
        solves,
        directions: Vec::new(),
        samples: samples
            .into_iter()
            .zip(results)
            .map(|(c, e)| (c, e.outcome))
            .collect(),
        counts,
        domain,
    }
}

/// Rays of the traced polygons of grid and Voronoi regions.
const TRACE_RAYS: usize = 256;

/// The global region by the grid method: lattice points `(i h, j h)` inside the domain, each
/// with its `h × h` cell.
pub fn grid(
    model: &RobotModel,
    spec: &ModelStanceSpec,
    kind: RegionKind,
    cfg: &RegionConfig,
    resolution: f64,
    ws: &mut RegionWorkspace,
) -> GlobalRegion {
    let method = GlobalMethod::Grid { resolution };
    let Some((domain, ds)) = sampling_domain(model, spec, cfg, ws) else {
        return GlobalRegion::failed(method, GlobalStatus::IkFailure);
    };
    let h = resolution;
    let mut samples = Vec::new();
    if domain.len() >= 3 {
        let (lo, hi) = bbox(&domain);
        // Bounded before anything is allocated: the lattice points of the domain are about
        // its area over h² (the bounding box's count would refuse thin slanted domains).
        let estimate = domain.area() / (h * h);
        let span = ((hi[0] - lo[0]) / h + 1.0) * ((hi[1] - lo[1]) / h + 1.0);
        if !(estimate <= crate::bounds::MAX_SAMPLES as f64 && span <= 1e9) {
            return GlobalRegion {
                domain,
                solves: ds,
                ..GlobalRegion::failed(method, GlobalStatus::TooManySamples)
            };
        }
        let (i0, i1) = ((lo[0] / h).ceil() as i64, (hi[0] / h).floor() as i64);
        let (j0, j1) = ((lo[1] / h).ceil() as i64, (hi[1] / h).floor() as i64);
        for j in j0..=j1 {
            for i in i0..=i1 {
                let c = [i as f64 * h, j as f64 * h];
                if domain.contains(c, 0.0) {
                    samples.push(c);
                }
            }
        }
    }
    let results = evaluate_all(model, spec, kind, cfg, &samples, (&[], &[]));
    // The 8 lattice neighbours; a missing one (outside the domain) puts the cell at the edge.
    let index: std::collections::HashMap<(i64, i64), usize> = samples
        .iter()
        .enumerate()
        .map(|(k, c)| (((c[0] / h).round() as i64, (c[1] / h).round() as i64), k))
        .collect();
    let mut edge = vec![false; samples.len()];
    let adjacency: Vec<Vec<(usize, f64)>> = samples
        .iter()
        .enumerate()
        .map(|(k, c)| {
            let (i, j) = ((c[0] / h).round() as i64, (c[1] / h).round() as i64);
            let mut v = Vec::with_capacity(8);
            for (di, dj) in [
                (-1, -1),
                (0, -1),
                (1, -1),
                (-1, 0),
                (1, 0),
                (-1, 1),
                (0, 1),
                (1, 1),
            ] {
                match index.get(&(i + di, j + dj)) {
                    // Diagonal neighbours share a corner, the others an edge of length h.
                    Some(&n) => v.push((n, if di == 0 || dj == 0 { h } else { 0.0 })),
                    None => edge[k] = true,
                }
            }
            v
        })
        .collect();
    let square = |c: Vec2| {
        ConvexPolygon::rectangle(
            [c[0] - 0.5 * h, c[1] - 0.5 * h],
            [c[0] + 0.5 * h, c[1] + 0.5 * h],
        )
        .intersection(&domain)
    };
    let cells: Vec<ConvexPolygon> = samples.iter().map(|c| square(*c)).collect();
    // The lattice cells outside the domain's samples that border a feasible cell: part of
    // them may be feasible (the domain's edge runs through them).
    // Their feasible part in the area: what the local region of the feasible sample next to
    // them covers (the largest, over the feasible samples beside them).
    let mut border = std::collections::BTreeMap::new();
    for (k, c) in samples.iter().enumerate() {
        if results[k].outcome != SampleOutcome::Feasible || !edge[k] {
            continue;
        }
        let (i, j) = ((c[0] / h).round() as i64, (c[1] / h).round() as i64);
        for di in -1..=1 {
            for dj in -1..=1 {
                if !index.contains_key(&(i + di, j + dj)) {
                    border
                        .entry((i + di, j + dj))
                        .or_insert_with(Vec::new)
                        .push(k);
                }
            }
        }
    }
    let mut extra = Vec::new();
    let mut extra_area = 0.0;
    for ((i, j), next) in border {
        let cell = square([i as f64 * h, j as f64 * h]);
        if cell.len() < 3 {
            continue;
        }
        extra_area += next
            .iter()
            .filter_map(|&k| results[k].region.as_ref())
            .map(|r| r.intersection(&cell).area())
            .fold(0.0, f64::max);
        extra.push(cell);
    }
    let mut g = assemble(
        method, domain, ds, samples, &results, &cells, &adjacency, &edge, extra,
    );
    g.area += extra_area;
    g
}

/// The global region by the Voronoi method: `n` samples in the domain, their Voronoi cells
/// clipped to the domain. A fraction `1 − refine` of them are uniform in the domain
/// (rejection sampling from its bounding box, SplitMix64 from `seed`); the rest are uniform in
/// the boundary cells of that first set — the cells of samples whose Voronoi neighbours
/// disagree with them on feasibility — where the area error of the method lives. With
/// `refine > 0` the first sample is the feasible start ([`super::start_point`]), and the
/// boundary is then bracketed on the samples' Delaunay edges ([`super::contour`]): the area, the
/// region and its bounds come from the crossings' loops; the hull (`G`) stays the cells'.
/// `refine = 0` is the thesis's method (the cells' quadrature).
#[allow(clippy::too_many_arguments)]
pub fn voronoi(
    model: &RobotModel,
    spec: &ModelStanceSpec,
    kind: RegionKind,
    cfg: &RegionConfig,
    n: usize,
    seed: u64,
    refine: f64,
    ws: &mut RegionWorkspace,
) -> GlobalRegion {
    let method = GlobalMethod::Voronoi {
        samples: n,
        seed,
        refine,
    };
    let Some((domain, ds)) = sampling_domain(model, spec, cfg, ws) else {
        return GlobalRegion::failed(method, GlobalStatus::IkFailure);
    };
    if domain.len() < 3 || domain.area() <= 0.0 {
        return assemble(
            method,
            domain,
            ds,
            Vec::new(),
            &[],
            &[],
            &[],
            &[],
            Vec::new(),
        );
    }
    let n1 = n - ((n as f64 * refine.clamp(0.0, 1.0)).round() as usize).min(n.saturating_sub(1));
    let mut rng = SplitMix64(seed);
    // A refined Voronoi's first sample is the feasible start (when there is one), so that a
    // region that the first draws miss is not reported empty.
    let (mut points, mut results) = (Vec::new(), Vec::new());
    let mut ds = ds;
    if refine > 0.0 {
        if let Ok(st) = super::start_point(model, spec, kind, cfg, ws) {
            ds += st.solves;
            results.push(evaluate(
                model,
                spec,
                kind,
                cfg,
                st.center,
                Some(&st.warm),
                ws,
            ));
            points.push(st.center);
        }
    }
    let first = draw(&domain, n1 - points.len(), &mut rng, |_| true);
    results.extend(evaluate_all(model, spec, kind, cfg, &first, (&[], &[])));
    points.extend(first);
    for round in 0..REFINE_ROUNDS {
        let m = (n - points.len()) / (REFINE_ROUNDS - round);
        if m == 0 {
            continue;
        }
        let cells = voronoi_cells(&domain, &points);
        let feasible: Vec<bool> = results
            .iter()
            .map(|r| r.outcome == SampleOutcome::Feasible)
            .collect();
        let adjacency = voronoi_adjacency(&cells, &points);
        let boundary: Vec<bool> = (0..points.len())
            .map(|i| {
                adjacency[i]
                    .iter()
                    .any(|&(j, _)| feasible[j] != feasible[i])
            })
            .collect();
        if !boundary.iter().any(|b| *b) {
            break;
        }
        let before = points.clone();
        let more = draw(&domain, m, &mut rng, |c| {
            let d2 = |q: Vec2| dot2(sub2(q, c), sub2(q, c));
            let k = (0..before.len())
                .min_by(|&a, &b| d2(before[a]).total_cmp(&d2(before[b])))
                .unwrap();
            boundary[k]
        });
        let found = evaluate_all(model, spec, kind, cfg, &more, (&points, &results));
        results.extend(found);
        points.extend(more);
    }
    let cells = voronoi_cells(&domain, &points);
    let adjacency = voronoi_adjacency(&cells, &points);
    // A cell with a vertex on the domain's boundary is at the edge.
    let edge: Vec<bool> = cells
        .iter()
        .map(|cell| {
            cell.vertices()
                .iter()
                .any(|v| domain.signed_distance(*v).is_some_and(|d| d < 1e-9))
        })
        .collect();
    let mut g = assemble(
        method,
        domain.clone(),
        ds,
        points.clone(),
        &results,
        &cells,
        &adjacency,
        &edge,
        Vec::new(),
    );
    if refine > 0.0 && g.center.is_some() {
        let c = contour(model, spec, kind, cfg, &domain, &points, &results);
        g.area = c.area;
        g.bounds = c.bounds;
        g.region = c.region;
        if !c.converged {
            g.status = GlobalStatus::NotConverged;
        }
        g.local_regions += c.evaluations;
        g.solves += c.evaluations;
        for &(p, o) in &c.edge_samples {
            g.counts.total += 1;
            g.counts.add(o);
            g.samples.push((p, o));
        }
    }
    g
}

/// The Voronoi neighbours of each point (cells sharing an edge) and the shared edge's length.
fn voronoi_adjacency(cells: &[ConvexPolygon], points: &[Vec2]) -> Vec<Vec<(usize, f64)>> {
    (0..points.len())
        .map(|i| {
            (0..points.len())
                .filter(|&j| j != i)
                .filter_map(|j| shared_edge(&cells[i], points[i], points[j]).map(|l| (j, l)))
                .collect()
        })
        .collect()
}

/// Boundary refinement rounds of [`voronoi`].
const REFINE_ROUNDS: usize = 3;

/// `n` uniform points of the domain that pass `keep`, by rejection from its bounding box
/// (capped at 1000 draws per point, so a sliver cannot loop for long).
fn draw(
    domain: &ConvexPolygon,
    n: usize,
    rng: &mut SplitMix64,
    keep: impl Fn(Vec2) -> bool,
) -> Vec<Vec2> {
    let (lo, hi) = bbox(domain);
    let mut out = Vec::with_capacity(n);
    let mut tries = 0usize;
    while out.len() < n && tries < 1000 * n.max(1) {
        tries += 1;
        let c = [rng.uniform(lo[0], hi[0]), rng.uniform(lo[1], hi[1])];
        if domain.contains(c, 0.0) && keep(c) {
            out.push(c);
        }
    }
    out
}

/// The edge the Voronoi cells of `p` (given) and `q` share: its length, `None` when they do
/// not (fewer than two of the cell's vertices on their bisector).
fn shared_edge(cell: &ConvexPolygon, p: Vec2, q: Vec2) -> Option<f64> {
    let a = sub2(q, p);
    let b = 0.5 * (dot2(q, q) - dot2(p, p));
    let tol = 1e-9 * norm2(a).max(1e-300);
    let on: Vec<Vec2> = cell
        .vertices()
        .iter()
        .copied()
        .filter(|v| (dot2(a, *v) - b).abs() <= tol * (1.0 + norm2(*v)))
        .collect();
    (on.len() >= 2).then(|| {
        on.iter()
            .flat_map(|u| on.iter().map(move |v| dist2(*u, *v)))
            .fold(0.0, f64::max)
    })
}

/// The Voronoi cells of `points` clipped to `domain`, in point order: each cell is the domain
/// cut by the bisectors of the nearer points, nearest first, until no farther point can cut
/// it (its distance exceeds twice the cell's radius about the point).
pub fn voronoi_cells(domain: &ConvexPolygon, points: &[Vec2]) -> Vec<ConvexPolygon> {
    /// Neighbours sorted first; the rest only when these do not close the cell.
    const NEAR: usize = 24;
    let sq = |a: Vec2, b: Vec2| dot2(sub2(a, b), sub2(a, b));
    let by_distance = |a: &(f64, usize), b: &(f64, usize)| a.0.total_cmp(&b.0).then(a.1.cmp(&b.1));
    let mut order: Vec<(f64, usize)> = Vec::with_capacity(points.len());
    points
        .iter()
        .enumerate()
        .map(|(i, &p)| {
            order.clear();
            order.extend(
                points
                    .iter()
                    .enumerate()
                    .filter(|&(j, _)| j != i)
                    .map(|(j, &q)| (sq(p, q), j)),
            );
            let near = NEAR.min(order.len());
            if near < order.len() {
                order.select_nth_unstable_by(near, by_distance);
            }
            order[..near].sort_unstable_by(by_distance);
            let mut cell: Vec<Vec2> = domain.vertices().to_vec();
            let mut next = Vec::with_capacity(cell.len() + 1);
            let mut k = 0;
            while k < order.len() {
                if k == near {
                    order[near..].sort_unstable_by(by_distance);
                }
                let (d2, j) = order[k];
                k += 1;
                let r2 = cell.iter().map(|v| sq(*v, p)).fold(0.0, f64::max);
                if d2 > 4.0 * r2 || cell.is_empty() {
                    break;
                }
                let q = points[j];
                clip(
                    &cell,
                    sub2(q, p),
                    0.5 * (dot2(q, q) - dot2(p, p)),
                    &mut next,
                );
                std::mem::swap(&mut cell, &mut next);
            }
            ConvexPolygon::hull(&cell)
        })
        .collect()
}

/// Sutherland–Hodgman: the part of the convex polygon `poly` (CCW) with `a·x ≤ b`, into `out`.
fn clip(poly: &[Vec2], a: Vec2, b: f64, out: &mut Vec<Vec2>) {
    out.clear();
    let k = poly.len();
    for i in 0..k {
        let (p, q) = (poly[i], poly[(i + 1) % k]);
        let (sp, sq) = (dot2(a, p) - b, dot2(a, q) - b);
        if sp <= 0.0 {
            out.push(p);
        }
        if (sp < 0.0 && sq > 0.0) || (sp > 0.0 && sq < 0.0) {
            out.push(add2(p, scale2(sub2(q, p), sp / (sp - sq))));
        }
    }
}

fn bbox(p: &ConvexPolygon) -> (Vec2, Vec2) {
    let mut lo = [f64::INFINITY; 2];
    let mut hi = [f64::NEG_INFINITY; 2];
    for v in p.vertices() {
        for k in 0..2 {
            lo[k] = lo[k].min(v[k]);
            hi[k] = hi[k].max(v[k]);
        }
    }
    (lo, hi)
}
