//! The registry of analysis kinds: one list, each kind's keys those of its settings struct,
//! the same settings in a job's `[[analysis]]` and in an `eval` problem.

use legfeas::analysis::registry::{self, fields_of, KINDS};
use legfeas::analysis::Analysis;
use serde_json::json;

#[test]
fn kinds_are_listed_once_with_their_settings_keys() {
    let mut names: Vec<&str> = KINDS.iter().map(|k| k.name).collect();
    names.sort();
    names.dedup();
    assert_eq!(names.len(), KINDS.len());
    // The keys are read from the settings structs themselves.
    assert_eq!(
        fields_of::<legfeas::analysis::local::LocalSettings>(),
        ["tolerance", "solver"]
    );
    let g = fields_of::<legfeas::analysis::global::GlobalSettings>();
    for k in [
        "region",
        "method",
        "directions",
        "samples",
        "heights",
        "tolerance",
        "solver",
    ] {
        assert!(g.contains(&k), "{k} not among {g:?}");
    }
    for k in KINDS {
        assert!(!(k.keys)().is_empty(), "{}: no settings keys", k.name);
        // Every kind resolves its defaults where it has them, or names what is missing.
        match (k.resolve)(json!({})) {
            Ok(_) => {}
            Err(e) => assert_eq!((k.name, e.path.as_str()), (k.name, "method")),
        }
    }
}

#[test]
fn a_job_table_and_a_problem_give_the_same_analysis() {
    // The job's table: kind and settings.
    let (job, note) = registry::resolve(json!({
        "kind": "global_region", "method": "voronoi", "samples": 120, "seed": 3,
        "tolerance": {"area_rel": 1e-3}
    }))
    .unwrap();
    assert!(note.is_none());
    // The same settings among a problem's stance keys.
    let mut p = legfeas::eval::parse_with(
        &std::fs::read_to_string(crate::common::repo().join("jobs/hyq_global_voronoi.json"))
            .unwrap(),
        &legfeas::eval::ShippedModels,
    )
    .unwrap();
    let legfeas::eval::Problem::GlobalRegion(g) = &mut p else {
        panic!("a global region problem")
    };
    let Analysis::Global {
        kind,
        config,
        method,
    } = &job
    else {
        panic!("a global region analysis")
    };
    let mut v: serde_json::Value = crate::common::read_json("jobs/hyq_global_voronoi.json");
    for (k, x) in [
        ("method", json!("voronoi")),
        ("samples", json!(120)),
        ("seed", json!(3)),
    ] {
        v[k] = x;
    }
    v["tolerance"] = json!({"area_rel": 1e-3});
    let legfeas::eval::Problem::GlobalRegion(h) =
        legfeas::eval::parse_value_with(v, &legfeas::eval::ShippedModels).unwrap()
    else {
        panic!("a global region problem")
    };
    assert_eq!(
        (h.base.kind, &h.base.config.projection, &h.method),
        (*kind, &config.projection, method)
    );
    assert_ne!(g.method, h.method, "the settings were changed");
    // A former name is accepted with a note; an unknown one is named with the nearest.
    let (_, note) = registry::resolve(json!({"kind": "fwp"})).unwrap();
    assert!(note.unwrap().contains("wrench_polytope"));
    let e = registry::resolve(json!({"kind": "volumes"})).unwrap_err();
    assert!(
        e.message.contains("did you mean \"volume\""),
        "{}",
        e.message
    );
    // A key of another kind says whose it is.
    let e = registry::resolve(json!({"kind": "feasible", "heights": [0.5]})).unwrap_err();
    assert_eq!(e.path, "heights");
    assert!(
        e.message.contains("is a setting of kind") && e.message.contains("\"volume\""),
        "{}",
        e.message
    );
}
