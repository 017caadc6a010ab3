//! Fixtures shared by the test modules.

use legfeas::eval::{parse, Problem, RegionProblem};
use legfeas::feasibility::*;
use legfeas::geometry::ConvexPolygon;
use legfeas::math::*;
use std::path::PathBuf;

pub fn repo() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

/// Reads a problem file of `tests/reference/<sub>/<name>.problem.json`.
pub fn reference_problem(sub: &str, name: &str) -> RegionProblem {
    let path = repo().join(format!("tests/reference/{sub}/{name}.problem.json"));
    let text = std::fs::read_to_string(&path).unwrap();
    match parse(&text).unwrap() {
        Problem::Region(p) => p,
        other => panic!("{name} is not a raw region problem: {other:?}"),
    }
}

pub fn read_json(path: &str) -> serde_json::Value {
    serde_json::from_str(&std::fs::read_to_string(repo().join(path)).unwrap()).unwrap()
}

/// HyQ at its nominal stance (the shared reference case): four legs, jet-leg's torque
/// limits, leg gravity torques zero.
pub fn hyq4() -> Stance {
    reference_problem("shared", "hyq_flat4_mu08_feasible").stance
}

/// HyQ with the right hind leg lifted.
pub fn hyq3() -> Stance {
    let mut s = hyq4();
    s.contacts.truncate(3);
    s
}

pub fn region(stance: &Stance, kind: RegionKind) -> RegionOutcome {
    region_with(stance, kind, &RegionConfig::default())
}

pub fn region_with(stance: &Stance, kind: RegionKind, cfg: &RegionConfig) -> RegionOutcome {
    compute_region(stance, kind, cfg, &mut RegionWorkspace::new())
}

/// A configuration that converges to within ~1e-9 m.
pub fn tight() -> RegionConfig {
    let mut c = RegionConfig::default();
    c.projection.area_abs = 1e-14;
    c.projection.area_rel = 0.0;
    c.projection.distance = 1e-10;
    c.projection.max_solves = 5000;
    c
}

pub fn clarabel() -> RegionConfig {
    RegionConfig {
        backend: Backend::Clarabel,
        ..RegionConfig::default()
    }
}

/// Flat unilateral contacts at the given xy points (z = 0).
pub fn flat_stance(mass: f64, xy: &[Vec2], mu: f64) -> Stance {
    Stance::new(
        mass,
        xy.iter()
            .map(|p| Contact::flat([p[0], p[1], 0.0], mu))
            .collect(),
    )
}

/// Max |h_P(a) − h_Q(a)| over `n` directions: a lower bound of the Hausdorff distance that is
/// exact in the limit.
pub fn support_gap(p: &ConvexPolygon, q: &ConvexPolygon, n: usize) -> f64 {
    (0..n)
        .map(|k| {
            let a = unit_at(std::f64::consts::TAU * k as f64 / n as f64);
            (p.support(a) - q.support(a)).abs()
        })
        .fold(0.0, f64::max)
}

/// Is `c` feasible for `kind`, by `backend`? Panics on a solver failure.
pub fn feasible_at(stance: &Stance, kind: RegionKind, c: Vec2, backend: Backend) -> bool {
    let cfg = RegionConfig {
        backend,
        ..RegionConfig::default()
    };
    is_feasible(stance, kind, c, &cfg, &mut RegionWorkspace::new())
        .unwrap_or_else(|| panic!("{backend:?} failed at {c:?} for {kind:?}: {stance:?}"))
}

/// HyQ's footholds on flat ground (lf, rf, lh, rh).
pub const HYQ_FEET: [[f64; 2]; 4] = [[0.37, 0.33], [0.37, -0.33], [-0.37, 0.33], [-0.37, -0.33]];

/// A model-based HyQ stance: the first `legs` footholds of [`HYQ_FEET`] (μ = 0.7), the trunk
/// at `trunk` level, a payload at the trunk origin.
pub fn hyq_model_spec(
    payload: f64,
    legs: usize,
    trunk: [f64; 3],
) -> legfeas::robot::stance::ModelStanceSpec {
    use legfeas::robot::stance::*;
    let feet = HYQ_FEET.iter().take(legs);
    let mut spec = ModelStanceSpec::flat(
        trunk,
        feet.enumerate().map(|(i, p)| (i, [p[0], p[1], 0.0])),
        0.7,
    );
    spec.payload = (payload > 0.0).then_some(Payload {
        mass: payload,
        position: [0.0; 3],
    });
    spec
}

/// A scratch folder `legfeas-<label>-<pid>` in the system's temporary directory, made empty,
/// and removed when dropped — unless the test is panicking, so a failure can be looked at.
pub struct TempDir(PathBuf);

impl TempDir {
    pub fn new(label: &str) -> Self {
        let d = std::env::temp_dir().join(format!("legfeas-{label}-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&d);
        std::fs::create_dir_all(&d).unwrap();
        TempDir(d)
    }
}

impl std::ops::Deref for TempDir {
    type Target = std::path::Path;
    fn deref(&self) -> &std::path::Path {
        &self.0
    }
}

impl AsRef<std::path::Path> for TempDir {
    fn as_ref(&self) -> &std::path::Path {
        &self.0
    }
}

impl Drop for TempDir {
    fn drop(&mut self) {
        if !std::thread::panicking() {
            let _ = std::fs::remove_dir_all(&self.0);
        }
    }
}
