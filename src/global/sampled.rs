//! Layer 5 (global) — may use: math, lp, geometry, feasibility, robot, rayon.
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

use super::{place_trunk, GlobalMethod, GlobalRegion, GlobalStatus, SampleCounts};
use crate::feasibility::{compute_region, RegionConfig, RegionKind, RegionStatus, RegionWorkspace};
use crate::geometry::ConvexPolygon;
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
        let reach: f64 = l
            .joints
            .iter()
            .skip(1)
            .map(|j| j.placement.translation.vector.norm())
            .sum::<f64>()
            + l.foot.norm();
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

/// The outcome of one sample, its piece (local region ∩ cell) when feasible, and its solves.
fn evaluate(
    model: &RobotModel,
    spec: &ModelStanceSpec,
    kind: RegionKind,
    cfg: &RegionConfig,
    c: Vec2,
    cell: &ConvexPolygon,
    ws: &mut RegionWorkspace,
) -> (SampleOutcome, Option<ConvexPolygon>, usize) {
    let Some(ms) = place_trunk(model, spec, c) else {
        return (SampleOutcome::Unreachable, None, 0);
    };
    let r = compute_region(&ms.stance, kind, cfg, ws);
    match r.status {
        RegionStatus::Empty => return (SampleOutcome::Empty, None, r.solves),
        RegionStatus::SolverError | RegionStatus::MaxSolves => {
            return (SampleOutcome::Failed, None, r.solves)
        }
        _ => {}
    }
    match r.polygon.signed_distance(c) {
        Some(d) if d >= -1e-9 => (
            SampleOutcome::Feasible,
            Some(r.polygon.intersection(cell)),
            r.solves,
        ),
        _ => (SampleOutcome::Outside, None, r.solves),
    }
}

/// The sampled global region: every sample with its cell, evaluated in parallel and merged
/// in order.
#[allow(clippy::too_many_arguments)]
fn sampled(
    model: &RobotModel,
    spec: &ModelStanceSpec,
    kind: RegionKind,
    cfg: &RegionConfig,
    method: GlobalMethod,
    domain: ConvexPolygon,
    domain_solves: usize,
    samples: Vec<(Vec2, ConvexPolygon)>,
) -> GlobalRegion {
    let results: Vec<(SampleOutcome, Option<ConvexPolygon>, usize)> = samples
        .par_iter()
        .map_init(RegionWorkspace::new, |ws, (c, cell)| {
            evaluate(model, spec, kind, cfg, *c, cell, ws)
        })
        .collect();
    let mut counts = SampleCounts {
        total: samples.len(),
        ..Default::default()
    };
    let mut solves = domain_solves;
    let mut local_regions = 0;
    let mut pts = Vec::new();
    for (o, piece, s) in &results {
        solves += s;
        if *o != SampleOutcome::Unreachable {
            local_regions += 1;
        }
        match o {
            SampleOutcome::Feasible => counts.feasible += 1,
            SampleOutcome::Outside => counts.outside += 1,
            SampleOutcome::Unreachable => counts.unreachable += 1,
            SampleOutcome::Empty => counts.empty += 1,
            SampleOutcome::Failed => counts.failed += 1,
        }
        if let Some(p) = piece {
            pts.extend_from_slice(p.vertices());
        }
    }
    let polygon = ConvexPolygon::hull(&pts);
    let status = if counts.feasible == 0 {
        GlobalStatus::Empty
    } else {
        GlobalStatus::Ok
    };
    GlobalRegion {
        method,
        status,
        area: polygon.area(),
        polygon,
        local_regions,
        solves,
        directions: Vec::new(),
        samples: samples
            .iter()
            .zip(&results)
            .map(|((c, _), (o, _, _))| (*c, *o))
            .collect(),
        counts,
        domain,
    }
}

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
        let (i0, i1) = ((lo[0] / h).ceil() as i64, (hi[0] / h).floor() as i64);
        let (j0, j1) = ((lo[1] / h).ceil() as i64, (hi[1] / h).floor() as i64);
        for j in j0..=j1 {
            for i in i0..=i1 {
                let c = [i as f64 * h, j as f64 * h];
                if domain.contains(c, 0.0) {
                    let cell = ConvexPolygon::rectangle(
                        [c[0] - 0.5 * h, c[1] - 0.5 * h],
                        [c[0] + 0.5 * h, c[1] + 0.5 * h],
                    );
                    samples.push((c, cell));
                }
            }
        }
    }
    sampled(model, spec, kind, cfg, method, domain, ds, samples)
}

/// The global region by the Voronoi method: `n` uniform samples in the domain (rejection
/// sampling from its bounding box with SplitMix64 from `seed`), their Voronoi cells clipped
/// to the domain.
pub fn voronoi(
    model: &RobotModel,
    spec: &ModelStanceSpec,
    kind: RegionKind,
    cfg: &RegionConfig,
    n: usize,
    seed: u64,
    ws: &mut RegionWorkspace,
) -> GlobalRegion {
    let method = GlobalMethod::Voronoi { samples: n, seed };
    let Some((domain, ds)) = sampling_domain(model, spec, cfg, ws) else {
        return GlobalRegion::failed(method, GlobalStatus::IkFailure);
    };
    let mut points = Vec::with_capacity(n);
    if domain.len() >= 3 && domain.area() > 0.0 {
        let (lo, hi) = bbox(&domain);
        let mut rng = SplitMix64(seed);
        // The domain fills at least 1/1000 of its box for any sane input; the cap keeps a
        // sliver from looping for long.
        let mut tries = 0usize;
        while points.len() < n && tries < 1000 * n.max(1) {
            tries += 1;
            let c = [rng.uniform(lo[0], hi[0]), rng.uniform(lo[1], hi[1])];
            if domain.contains(c, 0.0) {
                points.push(c);
            }
        }
    }
    let cells = voronoi_cells(&domain, &points);
    let samples = points.into_iter().zip(cells).collect();
    sampled(model, spec, kind, cfg, method, domain, ds, samples)
}

/// The Voronoi cells of `points` clipped to `domain`, in point order: each cell is the domain
/// cut by the bisectors of the nearer points, nearest first, until no farther point can cut
/// it (its distance exceeds twice the cell's radius about the point).
pub fn voronoi_cells(domain: &ConvexPolygon, points: &[Vec2]) -> Vec<ConvexPolygon> {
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
                    .map(|(j, &q)| (dist2(p, q), j)),
            );
            order.sort_by(|a, b| a.0.total_cmp(&b.0).then(a.1.cmp(&b.1)));
            let mut cell = domain.clone();
            for &(d, j) in &order {
                let radius = cell
                    .vertices()
                    .iter()
                    .map(|v| dist2(*v, p))
                    .fold(0.0, f64::max);
                if d > 2.0 * radius || cell.is_empty() {
                    break;
                }
                let q = points[j];
                let a = sub2(q, p);
                let b = 0.5 * (dot2(q, q) - dot2(p, p));
                cell = cell.clip_halfplane(a, b);
            }
            cell
        })
        .collect()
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
