//! Agreement with answers computed independently of legfeas.
//!
//! * `tests/reference/shared/` — the project's reference cases (exact LP support values and
//!   double-description projections, Pinocchio kinematics), copied from `shared/reference/`;
//! * `tests/reference/scipy/` — our own cases, support values by scipy's HiGHS
//!   (`generate.py`, see `PROVENANCE.md`).
//!
//! Each problem goes through the whole `eval` path: parse, solve, result JSON.

use crate::common::*;
use legfeas::eval::{parse, solve, to_json, Workspace};
use legfeas::geometry::ConvexPolygon;
use legfeas::math::*;

fn eval_file(path: &str) -> serde_json::Value {
    let text = std::fs::read_to_string(repo().join(path)).unwrap();
    to_json(&solve(&parse(&text).unwrap(), &mut Workspace::default()))
}

fn vertices(v: &serde_json::Value) -> Vec<Vec2> {
    v.as_array()
        .unwrap()
        .iter()
        .map(|p| [p[0].as_f64().unwrap(), p[1].as_f64().unwrap()])
        .collect()
}

fn check_support(out: &serde_json::Value, dirs: &[Vec2], values: &[Option<f64>], tol: f64) {
    let poly = ConvexPolygon::hull(&vertices(&out["vertices"]));
    for (a, h) in dirs.iter().zip(values) {
        if let Some(h) = h {
            let mine = poly.support(*a);
            assert!((mine - h).abs() <= tol, "direction {a:?}: {mine} vs {h}");
        }
    }
}

fn shared_case(name: &str) -> (serde_json::Value, serde_json::Value) {
    let out = eval_file(&format!("tests/reference/shared/{name}.problem.json"));
    let exp = read_json(&format!("tests/reference/shared/{name}.expected.json"));
    (out, exp)
}

fn shared_supports(exp: &serde_json::Value) -> (Vec<Vec2>, Vec<Option<f64>>) {
    (
        vertices(&exp["support_directions"]),
        exp["support_values"]
            .as_array()
            .unwrap()
            .iter()
            .map(|v| v.as_f64())
            .collect(),
    )
}

#[test]
fn shared_bounded_friction_cases() {
    for name in ["friction_flat4_rect_mu05", "friction_tilt4_mu06"] {
        let (out, exp) = shared_case(name);
        assert_eq!(out["status"], "ok", "{name}");
        let (d, v) = shared_supports(&exp);
        check_support(&out, &d, &v, 1e-9);
        let mine = ConvexPolygon::hull(&vertices(&out["vertices"]));
        let theirs = ConvexPolygon::hull(&vertices(&exp["vertices"]));
        assert_eq!(mine.len(), theirs.len(), "{name}");
        assert!(mine.hausdorff(&theirs) < 1e-9, "{name}");
        assert!((out["area"].as_f64().unwrap() - exp["area"].as_f64().unwrap()).abs() < 1e-9);
    }
}

#[test]
fn shared_ladder_is_unbounded_with_the_reference_rays() {
    let (out, exp) = shared_case("friction_ladder4_mu10");
    assert_eq!(out["status"], "unbounded");
    let mut rays = vertices(&out["rays"]);
    let mut want = vertices(&exp["rays"]);
    let key = |r: &Vec2| r[1];
    rays.sort_by(|a, b| key(a).total_cmp(&key(b)));
    want.sort_by(|a, b| key(a).total_cmp(&key(b)));
    assert_eq!(rays.len(), want.len());
    for (a, b) in rays.iter().zip(&want) {
        assert!(dist2(*a, *b) < 1e-7, "{a:?} vs {b:?}");
    }
    // Where the reference support is finite, the clipped region's support must match it.
    let (d, v) = shared_supports(&exp);
    check_support(&out, &d, &v, 1e-9);
}

/// HyQ on flat ground: the shared reference vertices are exact to 1e-9 m. For the
/// actuation region the reference (720 sampled directions) lists one small vertex near
/// (0.3265, −0.3379) but not its three mirror images, which the region's symmetry implies and
/// which an LP confirms (every edge of our polygon is a supporting line, scipy check in
/// PROVENANCE.md): we require each reference vertex to be one of ours.
#[test]
fn shared_hyq_regions() {
    for (name, exact_count) in [
        ("hyq_flat4_mu08_feasible", true),
        ("hyq_flat4_mu08_actuation", false),
    ] {
        let (out, exp) = shared_case(name);
        assert_eq!(out["status"], "ok");
        let mine = vertices(&out["vertices"]);
        let theirs = vertices(&exp["vertices"]);
        for t in &theirs {
            let d = mine
                .iter()
                .map(|m| dist2(*m, *t))
                .fold(f64::INFINITY, f64::min);
            assert!(d < 1e-8, "{name}: reference vertex {t:?} missing ({d})");
        }
        if exact_count {
            assert_eq!(mine.len(), theirs.len());
        } else {
            assert_eq!(mine.len(), theirs.len() + 3);
        }
        // Accuracy of the default settings: within 0.5 mm (Hausdorff) of the exact region.
        let h = ConvexPolygon::hull(&mine).hausdorff(&ConvexPolygon::hull(&theirs));
        assert!(h < 5e-4, "{name}: {h}");
    }
}

/// Tight tolerances: within 1e-6 m of the exact polygon.
#[test]
fn tight_tolerance_accuracy() {
    let p = reference_problem("shared", "hyq_flat4_mu08_feasible");
    let exp = read_json("tests/reference/shared/hyq_flat4_mu08_feasible.expected.json");
    let r = region_with(&p.stance, p.kind, &tight());
    let theirs = ConvexPolygon::hull(&vertices(&exp["vertices"]));
    assert!(r.polygon.hausdorff(&theirs) < 1e-6);
}

#[test]
fn scipy_support_values() {
    let names = [
        "hyq_tri3_feasible",
        "hyq_tri3_actuation",
        "hyq_tri3_friction",
        "steps4_feasible_push",
        "steps4_friction_inner8",
        "flat4_friction_fmax",
        "climb_bilateral_feasible",
        "climb_bilateral_actuation",
    ];
    for name in names {
        let out = eval_file(&format!("tests/reference/scipy/{name}.problem.json"));
        assert_eq!(out["status"], "ok", "{name}");
        let sup = read_json(&format!("tests/reference/scipy/{name}.support.json"));
        let rows = sup["support"].as_array().unwrap();
        let d: Vec<Vec2> = rows
            .iter()
            .map(|r| {
                [
                    r["direction"][0].as_f64().unwrap(),
                    r["direction"][1].as_f64().unwrap(),
                ]
            })
            .collect();
        let v: Vec<Option<f64>> = rows.iter().map(|r| r["support"].as_f64()).collect();
        assert!(v.iter().all(|x| x.is_some()));
        // Default tolerances: within 0.5 mm; these polygons converge exactly.
        check_support(&out, &d, &v, 1e-8);
    }
}
