//! Layer 3 (feasibility) — may use: math, lp, geometry.
//!
//! One stance → the friction, actuation or feasible region, with its status.
//!
//! [`compute_region`] builds the equilibrium program once ([`super::stance::build_program`])
//! and projects it onto the CoM plane. Polyhedral programs go to the simplex's parametric
//! sweep ([`Simplex::parametric`]: the exact polygon, about one pivot per vertex) unless the
//! configuration asks for the iterative projection. Otherwise — cone programs, Clarabel
//! asked for, or a sweep that did not complete — the solver is wrapped in a [`SupportOracle`]
//! (one LP or SOCP per direction) and the iterative projection runs: polyhedral programs on
//! the warm-started simplex, with Clarabel as the fallback for a direction the simplex cannot
//! solve, cone programs on Clarabel.
//!
//! Statuses (SPEC §2.3): `ok`; `degenerate` (a segment or a point, returned as such); `empty`;
//! `unbounded` — the region reaches the clip box: the clipped polygon is returned with the
//! recession directions of the region, computed by projecting the recession cone of the
//! program (the same rows with zero right-hand sides) clipped to the unit box; `max_solves`;
//! `solver_error`. Every outcome is a value; nothing here panics on numerical input.

use super::contact::{ContactKind, FrictionModel};
use super::stance::{build_program, ComBox, RegionKind, Stance};
use crate::geometry::projection::{
    project, Projection, ProjectionConfig, ProjectionMethod, ProjectionStatus, Support,
    SupportOracle,
};
use crate::geometry::{polygon::ChebyshevScratch, ConvexPolygon};
pub use crate::lp::Backend;
use crate::lp::{conic::Conic, simplex::Simplex, LpSolver, LpStatus, Program};
use crate::math::*;

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum RegionStatus {
    Ok,
    Degenerate,
    Empty,
    Unbounded,
    MaxSolves,
    SolverError,
}

impl RegionStatus {
    pub fn name(self) -> &'static str {
        match self {
            RegionStatus::Ok => "ok",
            RegionStatus::Degenerate => "degenerate",
            RegionStatus::Empty => "empty",
            RegionStatus::Unbounded => "unbounded",
            RegionStatus::MaxSolves => "max_solves",
            RegionStatus::SolverError => "solver_error",
        }
    }
}

#[derive(Clone, Copy, Debug, PartialEq)]
pub struct RegionConfig {
    pub projection: ProjectionConfig,
    /// Clip box; `None`: the contacts' horizontal centroid ± [`RegionConfig::clip_half_width`].
    pub clip_box: Option<ComBox>,
    /// Half width (m) of the default clip box. Default 5.
    pub clip_half_width: f64,
    pub backend: Backend,
}

impl Default for RegionConfig {
    fn default() -> Self {
        RegionConfig {
            projection: ProjectionConfig::default(),
            clip_box: None,
            clip_half_width: 5.0,
            backend: Backend::Auto,
        }
    }
}

impl RegionConfig {
    pub(crate) fn com_box(&self, stance: &Stance) -> ComBox {
        self.clip_box.unwrap_or_else(|| {
            let c = stance.contact_centroid();
            let h = self.clip_half_width;
            ComBox {
                lo: [c[0] - h, c[1] - h],
                hi: [c[0] + h, c[1] + h],
            }
        })
    }
}

#[derive(Clone, Debug, PartialEq)]
pub struct RegionOutcome {
    pub status: RegionStatus,
    /// The inner (conservative) polygon, CCW; clipped to the box when unbounded.
    pub polygon: ConvexPolygon,
    /// The outer polygon (empty when it is not bounded).
    pub outer: ConvexPolygon,
    pub area: f64,
    pub outer_area: f64,
    /// Support queries (LP/SOCP solves), the recession-cone queries included.
    pub solves: usize,
    /// Recession directions (unit vectors, CCW), non-empty only when unbounded.
    pub rays: Vec<Vec2>,
    /// The method that produced the polygon: [`ProjectionMethod::Iterative`] where it was
    /// asked for, on cone programs, and after a parametric sweep that did not complete;
    /// otherwise the exact polygon, by the sweep or, for a friction region on coplanar flat
    /// contacts, in closed form (the support polygon, `solves` 0).
    pub method: ProjectionMethod,
}

/// Per-thread scratch: the solvers and the program buffer, reused across stances.
#[derive(Default)]
pub struct RegionWorkspace {
    program: Program,
    simplex: Simplex,
    conic: Conic,
    /// The support points of the parametric sweep.
    points: Vec<Vec2>,
    /// The Chebyshev disc's LP, for the rows built from a region.
    pub chebyshev: ChebyshevScratch,
}

impl RegionWorkspace {
    pub fn new() -> Self {
        Self::default()
    }
}

/// A support oracle backed by one LP/SOCP per direction over a loaded program.
struct LpOracle<'a> {
    ws: &'a mut RegionWorkspace,
    ci: usize,
    use_conic: bool,
    conic_loaded: bool,
    com_box: ComBox,
    box_hit: bool,
}

impl<'a> LpOracle<'a> {
    fn new(ws: &'a mut RegionWorkspace, ci: usize, backend: Backend, com_box: ComBox) -> Self {
        let use_conic = backend.is_conic_for(&ws.program);
        if use_conic {
            ws.conic.load(&ws.program);
        } else {
            ws.simplex.load(&ws.program);
        }
        LpOracle {
            ws,
            ci,
            use_conic,
            conic_loaded: use_conic,
            com_box,
            box_hit: false,
        }
    }

    fn point(&mut self, p: Vec2) -> Vec2 {
        self.box_hit |= on_box(&self.com_box, p);
        p
    }
}

/// Whether `p` lies on the clip box (the region reaches it).
fn on_box(b: &ComBox, p: Vec2) -> bool {
    let eps = 1e-9 * (1.0 + b.hi[0].abs().max(b.lo[0].abs()));
    p[0] <= b.lo[0] + eps || p[0] >= b.hi[0] - eps || p[1] <= b.lo[1] + eps || p[1] >= b.hi[1] - eps
}

/// The exact polygon of a linear program by the simplex's parametric sweep
/// ([`Simplex::parametric`]), with whether it reaches the clip box (an infeasible program is
/// the empty region); `None` when the sweep did not complete, for the iterative projection to
/// take over.
fn parametric(
    ws: &mut RegionWorkspace,
    ci: usize,
    com_box: &ComBox,
    pcfg: &ProjectionConfig,
) -> Option<(Projection, bool)> {
    ws.simplex.load(&ws.program);
    ws.points.clear();
    let (st, bases) = ws.simplex.parametric(
        ci,
        ci + 1,
        PARAMETRIC_START,
        pcfg.max_solves,
        &mut ws.points,
    );
    if st == LpStatus::Infeasible {
        // As the iterative projection reports it: no point, no outer bound.
        let empty = Projection {
            status: ProjectionStatus::Empty,
            inner: ConvexPolygon::default(),
            outer: ConvexPolygon::default(),
            inner_area: 0.0,
            outer_area: f64::INFINITY,
            solves: bases,
        };
        return Some((empty, false));
    }
    if st != LpStatus::Optimal {
        return None;
    }
    let box_hit = ws.points.iter().any(|&p| on_box(com_box, p));
    let inner = ConvexPolygon::hull_with_tol(&ws.points, pcfg.point_tol);
    let area = inner.area();
    Some((
        Projection {
            status: ProjectionStatus::Converged,
            outer: inner.clone(),
            inner,
            inner_area: area,
            outer_area: area,
            solves: bases,
        },
        box_hit,
    ))
}

/// The parametric sweep's first direction (0.5 rad): off the axes, like the iterative
/// projection's.
const PARAMETRIC_START: Vec2 = [0.877_582_561_890_372_8, 0.479_425_538_604_203];

impl SupportOracle for LpOracle<'_> {
    fn support(&mut self, a: Vec2) -> Support {
        let obj = [(self.ci, a[0]), (self.ci + 1, a[1])];
        if !self.use_conic {
            match self.ws.simplex.maximize(&obj) {
                LpStatus::Optimal => {
                    let x = self.ws.simplex.solution();
                    let p = [x[self.ci], x[self.ci + 1]];
                    return Support::Point(self.point(p));
                }
                LpStatus::Infeasible => return Support::Empty,
                _ => {
                    // Fall back to the interior point for this direction.
                    if !self.conic_loaded {
                        self.ws.conic.load(&self.ws.program);
                        self.conic_loaded = true;
                    }
                }
            }
        }
        match self.ws.conic.maximize(&obj) {
            LpStatus::Optimal => {
                let x = self.ws.conic.solution();
                let p = [x[self.ci], x[self.ci + 1]];
                Support::Point(self.point(p))
            }
            LpStatus::Infeasible => Support::Empty,
            _ => Support::Failed,
        }
    }
}

/// The default point tolerance of a backend: the simplex is exact to ~1e-12, Clarabel to
/// its gap tolerance.
fn point_tol(cfg: &RegionConfig, conic: bool) -> f64 {
    if conic {
        cfg.projection.point_tol.max(1e-7)
    } else {
        cfg.projection.point_tol
    }
}

/// Computes the region of `kind` for `stance`.
pub fn compute_region(
    stance: &Stance,
    kind: RegionKind,
    cfg: &RegionConfig,
    ws: &mut RegionWorkspace,
) -> RegionOutcome {
    let com_box = cfg.com_box(stance);
    if kind == RegionKind::Friction
        && cfg.backend == Backend::Auto
        && cfg.projection.method == ProjectionMethod::Parametric
    {
        if let Some(polygon) = support_polygon(stance, com_box, cfg.projection.point_tol) {
            let area = polygon.area();
            return RegionOutcome {
                status: RegionStatus::Ok,
                area,
                outer: polygon.clone(),
                polygon,
                outer_area: area,
                solves: 0,
                rays: Vec::new(),
                method: ProjectionMethod::Parametric,
            };
        }
    }
    let ci = stance.com_index();
    build_program(stance, kind, com_box, false, cfg.backend, &mut ws.program);
    let conic = cfg.backend.is_conic_for(&ws.program);
    let mut pcfg = cfg.projection;
    pcfg.point_tol = point_tol(cfg, conic);
    let (proj, box_hit, method) = project_program(ws, ci, com_box, cfg.backend, &pcfg);
    let mut solves = proj.solves;
    let mut status = match proj.status {
        ProjectionStatus::Converged => RegionStatus::Ok,
        ProjectionStatus::MaxSolves => RegionStatus::MaxSolves,
        ProjectionStatus::Empty => RegionStatus::Empty,
        ProjectionStatus::Failed => RegionStatus::SolverError,
    };
    let mut rays = Vec::new();
    if box_hit && matches!(status, RegionStatus::Ok | RegionStatus::MaxSolves) {
        status = RegionStatus::Unbounded;
        let (r, n) = recession_directions(stance, kind, cfg, ws, pcfg);
        rays = r;
        solves += n;
    }
    let polygon = proj.inner;
    if status == RegionStatus::Ok && is_degenerate(&polygon, pcfg.point_tol) {
        status = RegionStatus::Degenerate;
    }
    RegionOutcome {
        status,
        area: polygon.area(),
        polygon,
        outer: proj.outer,
        outer_area: proj.outer_area,
        solves,
        rays,
        method,
    }
}

/// Projects the loaded program onto the CoM variables `(ci, ci + 1)`: by the parametric
/// sweep where `pcfg` asks for it and the simplex solves the program, else (or when the sweep
/// does not complete) by the iterative projection. Returns the projection, whether it
/// reached the clip box, and the method that produced it.
fn project_program(
    ws: &mut RegionWorkspace,
    ci: usize,
    com_box: ComBox,
    backend: Backend,
    pcfg: &ProjectionConfig,
) -> (Projection, bool, ProjectionMethod) {
    let conic = backend.is_conic_for(&ws.program);
    if !conic && pcfg.method == ProjectionMethod::Parametric {
        if let Some((proj, box_hit)) = parametric(ws, ci, &com_box, pcfg) {
            return (proj, box_hit, ProjectionMethod::Parametric);
        }
    }
    let mut oracle = LpOracle::new(ws, ci, backend, com_box);
    let proj = project(&mut oracle, pcfg);
    (proj, oracle.box_hit, ProjectionMethod::Iterative)
}

/// The friction region in closed form where it is the support polygon (the convex hull of
/// the contact points' xy): gravity along −z and no other wrench, every contact unilateral
/// on one horizontal plane with its normal along +z, no cap on its normal force, and a
/// polyhedral friction model. Then vertical contact forces, which every friction pyramid
/// holds, balance gravity with the CoM anywhere over the hull; and no forces do with the CoM
/// outside it: the horizontal components sum to zero and, all at one height, add no moment
/// about a horizontal axis, so the CoM is the normal forces' weighted mean of the contact
/// points. (Contacts at different heights let friction couples move it beyond the hull.)
/// `None` otherwise, or when the hull is degenerate or leaves the CoM box: the program
/// decides.
fn support_polygon(stance: &Stance, com_box: ComBox, tol: f64) -> Option<ConvexPolygon> {
    let g = stance.gravity;
    let flat = g[0] == 0.0
        && g[1] == 0.0
        && g[2] < 0.0
        && stance.mass > 0.0
        && stance.external_force == [0.0; 3]
        && stance.external_torque == [0.0; 3]
        && !matches!(stance.friction, FrictionModel::Cone)
        && !stance.contacts.is_empty()
        && stance.contacts.iter().all(|c| {
            c.kind == ContactKind::Unilateral
                && c.position[2] == stance.contacts[0].position[2]
                && c.max_normal_force.is_none()
                && c.normal[0] == 0.0
                && c.normal[1] == 0.0
                && c.normal[2] > 0.0
        });
    if !flat {
        return None;
    }
    let xy: Vec<Vec2> = stance
        .contacts
        .iter()
        .map(|c| [c.position[0], c.position[1]])
        .collect();
    let hull = ConvexPolygon::hull(&xy);
    let inside = hull
        .vertices()
        .iter()
        .all(|v| (0..2).all(|k| v[k] >= com_box.lo[k] && v[k] <= com_box.hi[k]));
    (inside && !is_degenerate(&hull, tol)).then_some(hull)
}

/// A segment or a point: fewer than three vertices, or no width beyond the point tolerance.
fn is_degenerate(p: &ConvexPolygon, tol: f64) -> bool {
    p.len() < 3 || 2.0 * p.area() <= tol * p.perimeter()
}

/// The recession directions of the region: the projection of the program's recession cone
/// (zero right-hand sides) clipped to the unit box, read as a 2-D cone.
fn recession_directions(
    stance: &Stance,
    kind: RegionKind,
    cfg: &RegionConfig,
    ws: &mut RegionWorkspace,
    pcfg: ProjectionConfig,
) -> (Vec<Vec2>, usize) {
    let unit = ComBox {
        lo: [-1.0, -1.0],
        hi: [1.0, 1.0],
    };
    build_program(stance, kind, unit, true, cfg.backend, &mut ws.program);
    let mut rc = pcfg;
    rc.area_abs = rc.area_abs.min(1e-9);
    rc.area_rel = 0.0;
    rc.distance = rc.distance.min(1e-7);
    let (proj, _, _) = project_program(ws, stance.com_index(), unit, cfg.backend, &rc);
    (cone_generators(&proj.inner, 1e-6), proj.solves)
}

/// Generators of the 2-D cone `cone(Q)` for a polygon `Q` containing the origin: the
/// extreme directions, with the middle direction added when the cone is a half-plane and the
/// four axes when it is the whole plane.
pub(crate) fn cone_generators(q: &ConvexPolygon, tol: f64) -> Vec<Vec2> {
    if q.len() >= 3 && q.signed_distance([0.0, 0.0]).is_some_and(|d| d > tol) {
        return vec![[1.0, 0.0], [0.0, 1.0], [-1.0, 0.0], [0.0, -1.0]];
    }
    let mut angles: Vec<f64> = q
        .vertices()
        .iter()
        .filter(|v| norm2(**v) > tol)
        .map(|v| v[1].atan2(v[0]))
        .collect();
    if angles.is_empty() {
        return Vec::new();
    }
    angles.sort_by(f64::total_cmp);
    // The largest angular gap between consecutive directions is outside the cone.
    let k = angles.len();
    let mut gap_end = 0;
    let mut best = -1.0;
    for i in 0..k {
        let next = if i + 1 < k {
            angles[i + 1]
        } else {
            angles[0] + std::f64::consts::TAU
        };
        let g = next - angles[i];
        if g > best {
            best = g;
            gap_end = (i + 1) % k;
        }
    }
    let first = angles[gap_end];
    let span = std::f64::consts::TAU - best;
    let mut out = vec![unit_at(first)];
    if span > 1e-6 {
        if (span - std::f64::consts::PI).abs() <= 1e-6 {
            out.push(unit_at(first + 0.5 * span));
        }
        out.push(unit_at(first + span));
    }
    out
}

/// Is the CoM position `c` feasible for the region of `kind`? `None` when the solver fails.
pub fn is_feasible(
    stance: &Stance,
    kind: RegionKind,
    c: Vec2,
    cfg: &RegionConfig,
    ws: &mut RegionWorkspace,
) -> Option<bool> {
    build_program(
        stance,
        kind,
        ComBox { lo: c, hi: c },
        false,
        cfg.backend,
        &mut ws.program,
    );
    let conic = cfg.backend.is_conic_for(&ws.program);
    let st = if conic {
        ws.conic.load(&ws.program);
        ws.conic.maximize(&[])
    } else {
        ws.simplex.load(&ws.program);
        ws.simplex.maximize(&[])
    };
    match st {
        LpStatus::Optimal => Some(true),
        LpStatus::Infeasible => Some(false),
        _ => None,
    }
}

/// The answer of [`ray_exit`].
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum RayExit {
    /// The farthest feasible CoM on the ray is `origin + t·direction` (`t` may be negative
    /// when the region lies behind the origin on the line; at the clip box when the region
    /// is unbounded that way).
    Exit(f64),
    /// The line through the origin misses the region (or the region is empty).
    Miss,
    /// The solver failed.
    Failed,
}

/// The farthest CoM of the region of `kind` on the line `origin + t·direction`: one LP (or
/// SOCP) — the region's support in `direction` with the CoM held on the line — instead of
/// the whole region. `direction` must be a unit vector.
pub fn ray_exit(
    stance: &Stance,
    kind: RegionKind,
    origin: Vec2,
    direction: Vec2,
    cfg: &RegionConfig,
    ws: &mut RegionWorkspace,
) -> RayExit {
    let com_box = cfg.com_box(stance);
    let ci = stance.com_index();
    build_program(stance, kind, com_box, false, cfg.backend, &mut ws.program);
    // n·c = n·origin with n ⊥ direction.
    let n = [-direction[1], direction[0]];
    let mut row = vec![0.0; ws.program.n];
    row[ci] = n[0];
    row[ci + 1] = n[1];
    ws.program.push_eq(&row, dot2(n, origin));
    let obj = [(ci, direction[0]), (ci + 1, direction[1])];
    let conic = cfg.backend.is_conic_for(&ws.program);
    let mut st = LpStatus::NumericalError;
    if !conic {
        ws.simplex.load(&ws.program);
        st = ws.simplex.maximize(&obj);
        if st == LpStatus::Optimal {
            let x = ws.simplex.solution();
            return RayExit::Exit(dot2(sub2([x[ci], x[ci + 1]], origin), direction));
        }
    }
    if conic || !matches!(st, LpStatus::Infeasible) {
        ws.conic.load(&ws.program);
        st = ws.conic.maximize(&obj);
        if st == LpStatus::Optimal {
            let x = ws.conic.solution();
            return RayExit::Exit(dot2(sub2([x[ci], x[ci + 1]], origin), direction));
        }
    }
    match st {
        LpStatus::Infeasible => RayExit::Miss,
        _ => RayExit::Failed,
    }
}
