//! Fuzzing the two parsers in process (issue #12): arbitrary JSON for `eval` and arbitrary
//! TOML for jobs, built from the real vocabulary (keys, kinds, model and limb names) so that
//! the cases reach deep into validation, and random mutations of the shipped examples. The
//! property: parsing never panics, and what parses is usable (a raw region solves with a
//! status; a plan describes itself and decodes its first and last task).
//!
//! 2000 cases per target in the test suite; more with `FUZZ_CASES=200000 cargo test --release
//! fuzz` (about a minute per 20 000 cases on one core).

use crate::common::repo;
use legfeas::eval::{parse, solve, to_json, Problem, ShippedModels, Workspace};
use proptest::prelude::*;
use proptest::test_runner::{Config, TestRunner};

fn cases() -> u32 {
    std::env::var("FUZZ_CASES")
        .ok()
        .and_then(|s| s.parse().ok())
        .unwrap_or(2000)
}

const KEYS: &[&str] = &[
    "kind",
    "model",
    "contacts",
    "position",
    "normal",
    "mu",
    "limb",
    "actuation",
    "jacobian",
    "torque_max",
    "torque_min",
    "gravity_torque",
    "mass",
    "gravity",
    "com",
    "com_height",
    "friction",
    "edges",
    "tolerance",
    "area",
    "area_rel",
    "distance",
    "max_solves",
    "solver",
    "bounding_box",
    "trunk",
    "rpy",
    "height",
    "start",
    "payload",
    "method",
    "directions",
    "samples",
    "resolution",
    "heights",
    "from",
    "to",
    "step",
    "stance_times",
    "parameters",
    "dt",
    "apex_height",
    "bezier",
    "wrenches",
    "centre",
    "overrides",
    "torque_scale",
    "joint_positions",
    "max_normal_force",
    "external_force",
    "region",
    "seed",
    "refine",
    "with_samples",
    "fd_epsilon",
    "alpha",
    "epsilon",
    "max_iterations",
];

const WORDS: &[&str] = &[
    "feasible",
    "friction",
    "actuation",
    "kinematics",
    "limit_cycle",
    "global_region",
    "volume",
    "fwp",
    "hyq",
    "anymal_b",
    "solo12",
    "g1",
    "lf",
    "rf",
    "lh",
    "rh",
    "pyramid_outer",
    "cone",
    "sip",
    "grid",
    "voronoi",
    "bilateral",
    "auto",
    "clarabel",
    "chebyshev",
    "kfe",
    "",
];

fn number() -> impl Strategy<Value = f64> {
    prop_oneof![
        -2.0..2.0f64,
        Just(0.0),
        Just(-0.0),
        Just(1e300),
        Just(-1e300),
        Just(1e-300),
        Just(4.0),
        Just(100.0),
        Just(1e9),
        any::<f64>(),
    ]
}

fn json() -> impl Strategy<Value = serde_json::Value> {
    let leaf = prop_oneof![
        number().prop_map(|x| serde_json::json!(x)),
        (0u64..10).prop_map(|x| serde_json::json!(x)),
        prop::sample::select(WORDS).prop_map(|s| serde_json::json!(s)),
        any::<bool>().prop_map(|b| serde_json::json!(b)),
        Just(serde_json::Value::Null),
    ];
    leaf.prop_recursive(4, 48, 6, |inner| {
        prop_oneof![
            prop::collection::vec(inner.clone(), 0..6).prop_map(serde_json::Value::Array),
            prop::collection::btree_map(prop::sample::select(KEYS), inner, 0..8).prop_map(|m| {
                serde_json::Value::Object(m.into_iter().map(|(k, v)| (k.to_string(), v)).collect())
            }),
        ]
    })
}

/// A problem: an object with a known kind, arbitrary other keys.
fn problem() -> impl Strategy<Value = String> {
    (
        prop::sample::select(&WORDS[..8]),
        prop::collection::btree_map(prop::sample::select(KEYS), json(), 0..10),
    )
        .prop_map(|(kind, m)| {
            let mut o: serde_json::Map<String, serde_json::Value> =
                m.into_iter().map(|(k, v)| (k.to_string(), v)).collect();
            o.insert("kind".into(), serde_json::json!(kind));
            serde_json::Value::Object(o).to_string()
        })
}

/// Every leaf of `v`, mutably, in a fixed order.
fn leaves(v: &mut serde_json::Value) -> Vec<&mut serde_json::Value> {
    match v {
        serde_json::Value::Array(a) => a.iter_mut().flat_map(leaves).collect(),
        serde_json::Value::Object(m) => m.values_mut().flat_map(leaves).collect(),
        other => vec![other],
    }
}

fn examples(ext: &str) -> Vec<String> {
    let mut files: Vec<_> = std::fs::read_dir(repo().join("jobs"))
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|p| p.extension().is_some_and(|e| e == ext))
        .collect();
    files.sort();
    files
        .iter()
        .map(|p| std::fs::read_to_string(p).unwrap())
        .collect()
}

/// What parses is usable: a raw region solves to a status (a cheap check of the resolved
/// problem's consistency); other kinds are not solved here (they may be slow by design).
fn use_problem(text: &str) {
    if let Ok(Problem::Region(p)) = parse(text) {
        if p.stance.contacts.len() <= 8 {
            let s = solve(&Problem::Region(p), &mut Workspace::default());
            assert!(to_json(&s).get("status").is_some());
        }
    }
}

#[test]
fn fuzz_eval_arbitrary_problems() {
    let mut runner = TestRunner::new(Config::with_cases(cases()));
    runner
        .run(&problem(), |text| {
            use_problem(&text);
            Ok(())
        })
        .unwrap();
}

#[test]
fn fuzz_eval_mutated_examples() {
    let ex: Vec<serde_json::Value> = examples("json")
        .iter()
        .map(|t| serde_json::from_str(t).unwrap())
        .collect();
    let mut runner = TestRunner::new(Config::with_cases(cases()));
    let strat = (
        0..ex.len(),
        prop::collection::vec((any::<prop::sample::Index>(), json()), 1..4),
    );
    runner
        .run(&strat, |(i, muts)| {
            let mut v = ex[i].clone();
            for (at, new) in muts {
                let mut ls = leaves(&mut v);
                let k = at.index(ls.len());
                *ls[k] = new;
            }
            use_problem(&v.to_string());
            Ok(())
        })
        .unwrap();
}

fn use_job(text: &str) {
    if let Ok(plan) = legfeas::job::resolve(text, "fuzz.toml", "fuzz", &ShippedModels) {
        let _ = plan.describe();
        if let legfeas::job::plan::Work::Regions(_) = plan.work {
            for t in [0, plan.n_tasks - 1] {
                let tp = plan.task(t);
                let _ = plan.stance_spec(&tp);
            }
        } else {
            let _ = plan.cycle_task(plan.n_tasks - 1);
        }
        assert!(plan.n_chunks() >= 1);
    }
}

fn toml_of(v: &serde_json::Value) -> Option<toml::Value> {
    Some(match v {
        serde_json::Value::Null => return None,
        serde_json::Value::Bool(b) => toml::Value::Boolean(*b),
        serde_json::Value::Number(n) => match n.as_i64() {
            Some(i) => toml::Value::Integer(i),
            None => toml::Value::Float(n.as_f64().unwrap()),
        },
        serde_json::Value::String(s) => toml::Value::String(s.clone()),
        serde_json::Value::Array(a) => toml::Value::Array(a.iter().filter_map(toml_of).collect()),
        serde_json::Value::Object(m) => toml::Value::Table(
            m.iter()
                .filter_map(|(k, v)| toml_of(v).map(|t| (k.clone(), t)))
                .collect(),
        ),
    })
}

#[test]
fn fuzz_jobs_mutated_examples() {
    // The example jobs as JSON trees, mutated like the problems, written back as TOML (plus
    // raw text mutations: a byte flipped, a line dropped).
    let ex: Vec<serde_json::Value> = examples("toml")
        .iter()
        .map(|t| {
            let v: toml::Value = toml::from_str(t).unwrap();
            serde_json::to_value(v).unwrap()
        })
        .collect();
    let texts = examples("toml");
    let mut runner = TestRunner::new(Config::with_cases(cases()));
    let strat = (
        0..ex.len(),
        prop::collection::vec((any::<prop::sample::Index>(), json()), 1..4),
        any::<prop::sample::Index>(),
        any::<u8>(),
    );
    runner
        .run(&strat, |(i, muts, at, byte)| {
            let mut v = ex[i].clone();
            for (at, new) in muts {
                let mut ls = leaves(&mut v);
                let k = at.index(ls.len());
                *ls[k] = new;
            }
            if let Some(t) = toml_of(&v) {
                if let Ok(text) = toml::to_string(&t) {
                    use_job(&text);
                }
            }
            let mut raw = texts[i].clone().into_bytes();
            let k = at.index(raw.len());
            raw[k] = byte;
            use_job(&String::from_utf8_lossy(&raw));
            let lines: Vec<&str> = texts[i].lines().collect();
            let drop = at.index(lines.len());
            let cut: Vec<&str> = lines
                .iter()
                .enumerate()
                .filter(|(j, _)| *j != drop)
                .map(|(_, l)| *l)
                .collect();
            use_job(&cut.join("\n"));
            Ok(())
        })
        .unwrap();
}
