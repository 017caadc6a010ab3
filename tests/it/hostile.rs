//! The hostile user (issue #12): hundreds of generated bad inputs — mutations of the shipped
//! examples in every numeric field (NaN, ±inf, ±1e300, wrong types), empty and huge arrays,
//! unknown names, truncated files, byte-order marks, 10 MB values, sizes past every bound,
//! bad command lines and scheduler variables, bad model sidecars. Each runs the real binary
//! under a 4 GiB address-space limit and must exit 2 within 30 s, with no panic or signal,
//! naming the file and the key; the working directory stays untouched and a dataset already
//! in the output stays byte-identical. Valid but extreme inputs finish, with a status, within
//! 30 s. Also: every state a kill can leave in an output is recovered from.

use crate::common::repo;
use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

const LIMIT: Duration = Duration::from_secs(30);

fn tmp(name: &str) -> crate::common::TempDir {
    crate::common::TempDir::new(&format!("hostile-{name}"))
}

/// One run of the binary: exit code (None: killed by a signal), stderr, stdout, time.
struct Outcome {
    code: Option<i32>,
    stderr: String,
    stdout: String,
    elapsed: Duration,
}

/// Runs `legfeas ARGS` in `cwd` with `env`, under `ulimit -v` 4 GiB, killed past [`LIMIT`].
fn legfeas(cwd: &Path, args: &[String], env: &[(&str, &str)]) -> Outcome {
    let mut c = Command::new("sh");
    c.arg("-c")
        .arg("ulimit -v 4194304 && exec \"$0\" \"$@\"")
        .arg(env!("CARGO_BIN_EXE_legfeas"))
        .args(args)
        .current_dir(cwd)
        .stdin(Stdio::null())
        .stdout(Stdio::piped())
        .stderr(Stdio::piped());
    for v in [
        "SLURM_ARRAY_TASK_ID",
        "JOB_COMPLETION_INDEX",
        "AWS_BATCH_JOB_ARRAY_INDEX",
        "HQ_TASK_ID",
    ] {
        c.env_remove(v);
    }
    for (k, v) in env {
        c.env(k, v);
    }
    let start = Instant::now();
    let mut child = c.spawn().unwrap();
    // Read the pipes on threads so that a chatty child cannot block on a full pipe.
    let mut err_pipe = child.stderr.take().unwrap();
    let mut out_pipe = child.stdout.take().unwrap();
    let err_t = std::thread::spawn(move || {
        let mut s = Vec::new();
        std::io::Read::read_to_end(&mut err_pipe, &mut s).ok();
        s
    });
    let out_t = std::thread::spawn(move || {
        let mut s = Vec::new();
        std::io::Read::read_to_end(&mut out_pipe, &mut s).ok();
        s
    });
    let status = loop {
        if let Some(s) = child.try_wait().unwrap() {
            break Some(s);
        }
        if start.elapsed() > LIMIT {
            let _ = child.kill();
            let _ = child.wait();
            break None;
        }
        std::thread::sleep(Duration::from_millis(2));
    };
    let elapsed = start.elapsed();
    let stderr = String::from_utf8_lossy(&err_t.join().unwrap()).into_owned();
    let stdout = String::from_utf8_lossy(&out_t.join().unwrap()).into_owned();
    Outcome {
        code: status.and_then(|s| s.code()),
        stderr,
        stdout,
        elapsed,
    }
}

/// A bad-input case: the input file's name and text, the command line (with `{}` for the
/// file's path), what the error must name, and environment variables.
struct Case {
    file: String,
    text: Option<Vec<u8>>,
    args: Vec<String>,
    needles: Vec<String>,
    env: Vec<(&'static str, String)>,
    /// The message must name the input file (not for command-line and variable errors).
    names_file: bool,
}

fn case(file: &str, text: impl Into<Vec<u8>>, cmd: &str, needles: &[&str]) -> Case {
    Case {
        file: file.to_string(),
        text: Some(text.into()),
        args: cmd.split(' ').map(str::to_string).collect(),
        needles: needles.iter().map(|s| s.to_string()).collect(),
        env: Vec::new(),
        names_file: cmd.contains("{}"),
    }
}

/// Every numeric leaf of a JSON value, by path (`contacts[2].normal[1]`) and last key.
fn json_leaves(v: &serde_json::Value, path: &str, key: &str, out: &mut Vec<(String, String)>) {
    match v {
        serde_json::Value::Number(_) => out.push((path.to_string(), key.to_string())),
        serde_json::Value::Array(a) => {
            for (i, x) in a.iter().enumerate() {
                json_leaves(x, &format!("{path}[{i}]"), key, out);
            }
        }
        serde_json::Value::Object(m) => {
            for (k, x) in m {
                let p = if path.is_empty() {
                    k.clone()
                } else {
                    format!("{path}.{k}")
                };
                json_leaves(x, &p, k, out);
            }
        }
        _ => {}
    }
}

/// `v` with the leaf at `path` replaced by the raw JSON text `raw` (NaN and Infinity are not
/// JSON; Python writes them, so the problem parser reads them too).
fn json_with(v: &serde_json::Value, path: &str, raw: &str) -> String {
    const MARK: &str = "\u{1}legfeas-mutation\u{1}";
    let mut w = v.clone();
    let mut cur = &mut w;
    for part in path.split('.') {
        let (name, idx) = match part.find('[') {
            Some(i) => (&part[..i], &part[i..]),
            None => (part, ""),
        };
        if !name.is_empty() {
            cur = cur.get_mut(name).unwrap();
        }
        for ix in idx.split(['[', ']']).filter(|s| !s.is_empty()) {
            cur = cur.get_mut(ix.parse::<usize>().unwrap()).unwrap();
        }
    }
    *cur = serde_json::Value::String(MARK.into());
    serde_json::to_string_pretty(&w)
        .unwrap()
        .replace(&format!("\"{MARK}\""), raw)
}

/// Every numeric leaf of a TOML table, by dotted path and last key.
fn toml_leaves(v: &toml::Value, path: &str, key: &str, out: &mut Vec<(String, String)>) {
    match v {
        toml::Value::Integer(_) | toml::Value::Float(_) => {
            out.push((path.to_string(), key.to_string()))
        }
        toml::Value::Array(a) => {
            for (i, x) in a.iter().enumerate() {
                toml_leaves(x, &format!("{path}[{i}]"), key, out);
            }
        }
        toml::Value::Table(t) => {
            for (k, x) in t {
                let p = if path.is_empty() {
                    k.clone()
                } else {
                    format!("{path}.{k}")
                };
                toml_leaves(x, &p, k, out);
            }
        }
        _ => {}
    }
}

/// The TOML table with the leaf at `path` replaced.
fn toml_with(v: &toml::Table, path: &str, new: toml::Value) -> String {
    let mut w = toml::Value::Table(v.clone());
    let mut cur = &mut w;
    // Keys may hold dots when quoted ("torque_scale.kfe"): walk by the table's own keys.
    let mut rest = path.to_string();
    while !rest.is_empty() {
        if let Some(stripped) = rest.strip_prefix('[') {
            let close = stripped.find(']').unwrap();
            let i: usize = stripped[..close].parse().unwrap();
            cur = cur.get_mut(i).unwrap();
            rest = stripped[close + 1..].trim_start_matches('.').to_string();
            continue;
        }
        let table = cur.as_table_mut().unwrap();
        let key = table
            .keys()
            .filter(|k| {
                rest == **k
                    || rest.starts_with(&format!("{k}."))
                    || rest.starts_with(&format!("{k}["))
            })
            .max_by_key(|k| k.len())
            .unwrap()
            .clone();
        rest = rest[key.len()..].trim_start_matches('.').to_string();
        cur = table.get_mut(&key).unwrap();
    }
    *cur = new;
    toml::to_string(&w).unwrap()
}

fn example(name: &str) -> String {
    std::fs::read_to_string(repo().join("jobs").join(name)).unwrap()
}

/// Examples whose full run is quick, for the mutations that may still be valid (-0).
const QUICK_JSON: [&str; 4] = [
    "hyq_feasible.json",
    "hyq_model_feasible.json",
    "hyq_tri3_feasible.json",
    "limit_cycle_sweep.json",
];

fn cases() -> Vec<Case> {
    let mut out = Vec::new();
    let huge = "x".repeat(10 << 20);
    // 1. eval problems: every numeric leaf of every example set to NaN, ±Infinity, ±1e300 and
    //    a string; the error names the leaf's key.
    let mut json_files: Vec<String> = std::fs::read_dir(repo().join("jobs"))
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().to_string())
        .filter(|n| n.ends_with(".json"))
        .collect();
    json_files.sort();
    for f in &json_files {
        let v: serde_json::Value = serde_json::from_str(&example(f)).unwrap();
        let mut leaves = Vec::new();
        json_leaves(&v, "", "", &mut leaves);
        for (k, (path, key)) in leaves.iter().enumerate() {
            // Long Jacobians: every other leaf is enough, and all of every short file.
            if leaves.len() > 60 && k % 3 != 0 {
                continue;
            }
            for raw in ["NaN", "Infinity", "-Infinity", "1e300", "-1e300", "\"7\""] {
                // A negative value can be valid where the key is signed and small (e.g. a
                // 1e300 seed or index is a type error, a -1e300 height out of range): all
                // of these are refused.
                out.push(case(
                    &format!("m-{f}"),
                    json_with(&v, path, raw),
                    "eval {}",
                    &[key.as_str()],
                ));
            }
        }
        // Empty and huge arrays, an unknown key, an unknown kind, 10 MB values, truncation.
        for (mutation, needle) in [
            ("contacts", "contacts"),
            ("stance_times", "stance_times"),
            ("heights", "heights"),
        ] {
            if v.get(mutation).is_some() {
                let mut w = v.clone();
                w[mutation] = serde_json::json!([]);
                out.push(case(&format!("e-{f}"), w.to_string(), "eval {}", &[needle]));
            }
        }
        let mut w = v.clone();
        w["colour"] = serde_json::json!(3);
        out.push(case(
            &format!("u-{f}"),
            w.to_string(),
            "eval {}",
            &["colour"],
        ));
        let mut w = v.clone();
        w["kind"] = serde_json::json!(huge);
        let c = case(&format!("k-{f}"), w.to_string(), "eval {}", &["kind"]);
        out.push(c);
        let text = example(f);
        for cut in [1, text.len() / 3, text.len() / 2, text.len() - 2] {
            out.push(case(
                &format!("t{cut}-{f}"),
                &text.as_bytes()[..cut],
                "eval {}",
                &["JSON"],
            ));
        }
    }
    // Names: 10 MB or unknown model, limb, friction model, solver, method, centre, region.
    let model: serde_json::Value =
        serde_json::from_str(&example("hyq_model_feasible.json")).unwrap();
    for (path, value, needle) in [
        ("model", huge.as_str(), "model"),
        ("model", "hyqq", "did you mean"),
        ("contacts[0].limb", huge.as_str(), "contacts[0].limb"),
        ("contacts[0].limb", "lff", "contacts[0].limb"),
        ("contacts[0].kind", "sideways", "contacts[0].kind"),
        ("solver", "gurobi", "solver"),
    ] {
        let mut w = model.clone();
        let t = if path.contains('[') {
            &mut w["contacts"][0][path.rsplit('.').next().unwrap()]
        } else {
            &mut w[path]
        };
        *t = serde_json::json!(value);
        out.push(case("name.json", w.to_string(), "eval {}", &[needle]));
    }
    // Sizes past every bound.
    let mut w = model.clone();
    w["friction"] = serde_json::json!({"model": "pyramid_outer", "edges": 1_000_000_000u64});
    out.push(case(
        "edges.json",
        w.to_string(),
        "eval {}",
        &["friction.edges"],
    ));
    let mut w = model.clone();
    w["tolerance"] = serde_json::json!({"max_solves": 1_000_000_000_000u64});
    out.push(case(
        "solves.json",
        w.to_string(),
        "eval {}",
        &["max_solves"],
    ));
    let sip: serde_json::Value = serde_json::from_str(&example("hyq_global_sip.json")).unwrap();
    for (k, x, needle) in [
        (
            "directions",
            serde_json::json!(1_000_000_000u64),
            "directions",
        ),
        (
            "max_iterations",
            serde_json::json!(1_000_000_000u64),
            "max_iterations",
        ),
        ("epsilon", serde_json::json!(1e-300), "epsilon"),
        ("alpha", serde_json::json!(0.0), "alpha"),
    ] {
        let mut w = sip.clone();
        w[k] = x;
        out.push(case("sip.json", w.to_string(), "eval {}", &[needle]));
    }
    let vor: serde_json::Value = serde_json::from_str(&example("hyq_global_voronoi.json")).unwrap();
    for (k, x, needle) in [
        ("samples", serde_json::json!(2_000_000u64), "samples"),
        ("refine", serde_json::json!(0.95), "refine"),
    ] {
        let mut w = vor.clone();
        w[k] = x;
        out.push(case("voronoi.json", w.to_string(), "eval {}", &[needle]));
    }
    let vol: serde_json::Value = serde_json::from_str(&example("hyq_volume.json")).unwrap();
    for (h, needle) in [
        (
            serde_json::json!({"from": 0.0, "to": 100.0, "step": 1e-6}),
            "heights",
        ),
        (serde_json::json!({"from": 0.5, "to": 0.6}), "heights"),
        (serde_json::json!([0.5, "high"]), "heights"),
        (serde_json::json!(vec![0.5; 2000]), "heights"),
        (serde_json::json!("tall"), "heights"),
    ] {
        let mut w = vol.clone();
        w["heights"] = h;
        out.push(case("volume.json", w.to_string(), "eval {}", &[needle]));
    }
    let mut w = vol.clone();
    w["heights"] = serde_json::json!({"from": 0.45, "to": 0.75, "step": 0.001});
    w["method"] = serde_json::json!("voronoi");
    w.as_object_mut().unwrap().remove("directions");
    w["samples"] = serde_json::json!(5000);
    out.push(case(
        "volume-work.json",
        w.to_string(),
        "eval {}",
        &["samples"],
    ));
    let cyc = r#"{"kind": "limit_cycle", "stance_times": [0.1], "parameters": {PARAM}}"#;
    for (p, needle) in [
        ("\"dt\": 10.0", "parameters.dt"),
        ("\"mass\": 1e300", "parameters.mass"),
        ("\"dt\": 1e-7", "parameters.dt"),
        ("\"apex_height\": 1e6", "parameters.apex_height"),
        ("\"gravity\": 1e-300", "parameters.gravity"),
        ("\"bezier\": [1e-300, 0, 0, 0, 0]", "parameters.bezier"),
        ("\"bezier\": [1, 1, 1, 1]", "parameters.bezier"),
        ("\"apex_height\": 10, \"dt\": 1e-5", "parameters.dt"),
        (
            "\"radius_of_gyration\": -0.4",
            "parameters.radius_of_gyration",
        ),
    ] {
        out.push(case(
            "cycle.json",
            cyc.replace("PARAM", p),
            "eval {}",
            &[needle],
        ));
    }
    let many: Vec<f64> = (0..20_000).map(|i| 0.05 + i as f64 * 1e-5).collect();
    out.push(case(
        "cycles.json",
        serde_json::json!({"kind": "limit_cycle", "stance_times": many}).to_string(),
        "eval {}",
        &["stance_times"],
    ));
    out.push(case(
        "cycle.json",
        r#"{"kind": "limit_cycle", "stance_times": [1e-300]}"#,
        "eval {}",
        &["stance_times[0]"],
    ));
    let fwp: serde_json::Value = serde_json::from_str(&example("hyq_fwp.json")).unwrap();
    let mut w = fwp.clone();
    w["contacts"] = serde_json::json!(vec![fwp["contacts"][0].clone(); 7]);
    out.push(case("fwp.json", w.to_string(), "eval {}", &["contacts"]));
    let raw: serde_json::Value = serde_json::from_str(&example("hyq_feasible.json")).unwrap();
    let mut w = raw.clone();
    w["contacts"][0]["actuation"]["jacobian"] = serde_json::json!(vec![vec![0.1; 100]; 3]);
    out.push(case("jac.json", w.to_string(), "eval {}", &["jacobian"]));
    let mut w = raw.clone();
    w["contacts"] = serde_json::json!(vec![raw["contacts"][0].clone(); 100]);
    out.push(case(
        "contacts.json",
        w.to_string(),
        "eval {}",
        &["contacts"],
    ));
    for (what, text, needle) in [
        ("array.json", "[1, 2]", "JSON object"),
        ("empty.json", "", "JSON"),
        ("nokind.json", "{}", "kind"),
        ("kindnum.json", "{\"kind\": 3}", "kind"),
        ("binary.json", "\u{0}\u{1}\u{2}", "JSON"),
    ] {
        out.push(case(what, text, "eval {}", &[needle]));
    }
    out.push(case(
        "latin1.json",
        vec![b'{', 0xe9, b'}'],
        "eval {}",
        &["UTF-8"],
    ));
    // 2. Job files: every numeric leaf of every example job set to NaN, ±inf, ±1e300, a
    //    string; empty and huge values; truncations; sizes past every bound.
    let mut toml_files: Vec<String> = std::fs::read_dir(repo().join("jobs"))
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().to_string())
        .filter(|n| n.ends_with(".toml"))
        .collect();
    toml_files.sort();
    for f in &toml_files {
        let t: toml::Table = toml::from_str(&example(f)).unwrap();
        let mut leaves = Vec::new();
        toml_leaves(&toml::Value::Table(t.clone()), "", "", &mut leaves);
        for (path, key) in &leaves {
            if key == "schema_version" {
                continue;
            }
            for new in [
                toml::Value::Float(f64::NAN),
                toml::Value::Float(f64::INFINITY),
                toml::Value::Float(f64::NEG_INFINITY),
                toml::Value::Float(1e300),
                toml::Value::Float(-1e300),
                toml::Value::String("7".into()),
            ] {
                // A limit-cycle axis names its column by key; anything else by the leaf's key.
                out.push(case(
                    &format!("m-{f}"),
                    toml_with(&t, path, new),
                    "run {} --quiet",
                    &[key.as_str()],
                ));
            }
        }
        let text = example(f);
        for cut in [text.len() / 4, text.len() / 2] {
            // A cut inside a table still parses: only require the file to be named.
            out.push(case(
                &format!("t{cut}-{f}"),
                &text.as_bytes()[..cut],
                "run {} --quiet",
                &[],
            ));
        }
        let mut w = t.clone();
        w.insert("colour".into(), toml::Value::Integer(3));
        out.push(case(
            &format!("u-{f}"),
            toml::to_string(&w).unwrap(),
            "run {} --quiet",
            &["colour"],
        ));
        let mut w = t.clone();
        w.insert("output".into(), toml::Value::String(String::new()));
        out.push(case(
            &format!("o-{f}"),
            toml::to_string(&w).unwrap(),
            "run {} --quiet",
            &["output"],
        ));
        let mut w = t.clone();
        w.insert("name".into(), toml::Value::String(huge.clone()));
        out.push(case(
            &format!("n-{f}"),
            toml::to_string(&w).unwrap(),
            "run {} --quiet",
            &["name"],
        ));
        for (k, x) in [
            ("chunk_size", toml::Value::Integer(1_000_000_000_000)),
            ("chunk_size", toml::Value::Integer(i64::MAX)),
            ("chunk_size", toml::Value::Integer(0)),
            ("max_tasks", toml::Value::Integer(i64::MAX)),
            ("max_failed_fraction", toml::Value::Float(f64::NAN)),
        ] {
            let mut w = t.clone();
            let mut run = toml::Table::new();
            run.insert(k.into(), x);
            w.insert("run".into(), toml::Value::Table(run));
            out.push(case(
                &format!("r-{f}"),
                toml::to_string(&w).unwrap(),
                "run {} --quiet",
                &[k],
            ));
        }
    }
    let knee: toml::Table = toml::from_str(&example("hyq_payload_knee.toml")).unwrap();
    let stance = |k: &str, v: toml::Value| {
        let mut w = knee.clone();
        w["stance"].as_table_mut().unwrap().insert(k.into(), v);
        toml::to_string(&w).unwrap()
    };
    let nan3 = toml::Value::Array(vec![
        toml::Value::Float(f64::NAN),
        toml::Value::Float(0.0),
        toml::Value::Float(0.1),
    ]);
    for (k, v, needle) in [
        ("payload_position", nan3.clone(), "stance.payload_position"),
        ("trunk_rpy", nan3.clone(), "stance.trunk_rpy"),
        (
            "terrain_roll",
            toml::Value::Float(f64::NAN),
            "stance.terrain_roll",
        ),
        (
            "terrain_pitch",
            toml::Value::Float(f64::INFINITY),
            "stance.terrain_pitch",
        ),
        (
            "terrain_pitch",
            toml::Value::Float(2.0),
            "stance.terrain_pitch",
        ),
        (
            "friction_edges",
            toml::Value::Integer(1_000_000_000),
            "stance.friction_edges",
        ),
        (
            "friction",
            toml::Value::String(huge.clone()),
            "stance.friction",
        ),
        ("legs", toml::Value::Array(vec![]), "stance.legs"),
        ("mu", toml::Value::Float(-0.5), "stance.mu"),
        ("payload_kg", toml::Value::Float(1e300), "stance.payload_kg"),
    ] {
        out.push(case(
            "stance.toml",
            stance(k, v),
            "run {} --quiet",
            &[needle],
        ));
    }
    let samples = |n: i64| {
        format!(
            "{}\n[samples]\nn = {n}\nx = [-0.01, 0.01]\ny = [-0.01, 0.01]\n",
            example("hyq_payload_knee.toml")
        )
    };
    out.push(case(
        "samples.toml",
        samples(10_000_000_000_000),
        "run {} --quiet",
        &["samples.n"],
    ));
    out.push(case(
        "samples.toml",
        samples(10_000_000),
        "run {} --quiet",
        &["max_tasks"],
    ));
    let axis = |k: &str, v: &str| {
        example("hyq_payload_knee.toml").replacen("[axes]", &format!("[axes]\n{k} = {v}"), 1)
    };
    let long: Vec<String> = (0..2_000_000)
        .map(|i| format!("{}", i as f64 * 1e-6))
        .collect();
    for (k, v, needle) in [
        (
            "\"feet.dx\"",
            format!("[{}]", long.join(", ")),
            "an axis has at most",
        ),
        ("\"trunk.z\"", "[0.5, nan]".to_string(), "trunk.z"),
        ("\"feet.lf.dz\"", "[0.0, 1e300]".to_string(), "feet.lf.dz"),
        ("\"feet.xx.dz\"", "[0.0]".to_string(), "feet.xx.dz"),
        (
            &format!("\"{}\"", "y".repeat(1 << 20)),
            "[1.0]".to_string(),
            "unknown parameter",
        ),
        (
            "\"torque_max.kfe\"",
            "[1e300]".to_string(),
            "torque_max.kfe",
        ),
        ("\"torque_min.kfe\"", "[1000.0]".to_string(), "torque_min"),
        ("\"link_scale.kfe\"", "[-1.0]".to_string(), "link_scale.kfe"),
    ] {
        out.push(case("axis.toml", axis(k, &v), "run {} --quiet", &[needle]));
    }
    let global = example("hyq_global_study.toml");
    for (from, to, needle) in [
        (
            "directions = 32\n",
            "directions = 32\nmax_iterations = 1000000000\n",
            "max_iterations",
        ),
        (
            "heights = { from = 0.45, to = 0.75, step = 0.05 }",
            "heights = [0.5, nan]",
            "heights",
        ),
        (
            "heights = { from = 0.45, to = 0.75, step = 0.05 }",
            "heights = \"tall\"",
            "heights",
        ),
        (
            "heights = { from = 0.45, to = 0.75, step = 0.05 }",
            "heights = { from = 0.45, to = 0.75, step = 0.0 }",
            "heights.step",
        ),
        (
            "heights = { from = 0.45, to = 0.75, step = 0.05 }",
            "heights = { from = 0.45, to = 0.75, step = 1e-9 }",
            "heights",
        ),
    ] {
        assert!(global.contains(from), "{from}");
        out.push(case(
            "global.toml",
            global.replacen(from, to, 1),
            "run {} --quiet",
            &[needle],
        ));
    }
    let cycles = example("bounding_sweep.toml");
    let inline = "parameters = { mass = 80.0 }";
    assert!(cycles.contains(inline));
    for (params, needle) in [
        ("dt = 10.0", "cycle.parameters.dt"),
        ("mass = 1e300", "cycle.parameters.mass"),
        ("apex_height = 10.0, dt = 1e-5", "cycle.parameters.dt"),
        ("bezier = [0, 0, 0, 0, 0]", "cycle.parameters.bezier"),
        ("bezier = [1, 2]", "cycle.parameters.bezier"),
        ("colour = 3", "cycle.parameters.colour"),
    ] {
        let text = cycles.replacen(inline, &format!("parameters = {{ {params} }}"), 1);
        out.push(case("cycles.toml", text, "run {} --quiet", &[needle]));
    }
    out.push(case(
        "cycles.toml",
        cycles.replacen(
            "\"cycle.com_offset\" = [0.0, 0.02]",
            "\"cycle.dt\" = [1e-3, 1e-6]",
            1,
        ),
        "run {} --quiet",
        &["cycle.dt"],
    ));
    out.push(case(
        "cycles.toml",
        cycles.replacen(
            "[axes]",
            "[axes]\n\"cycle.apex_height\" = [0.07, 10.0]\n\"cycle.dt\" = [1e-3, 1e-5]",
            1,
        ),
        "run {} --quiet",
        &["most demanding"],
    ));
    // 3. BOMs are accepted (not errors): see `byte_order_marks_are_accepted`. Command lines
    //    and scheduler variables.
    let job = example("hyq_payload_knee.toml");
    for (args, needle) in [
        ("run {} --threads abc", "--threads"),
        ("run {} --shard-count 0", "--shard-count"),
        ("run {} --shard-index 5 --shard-count 2", "--shard-index 5"),
        ("run {} --output ", "output"),
        ("run {} --frobnicate", "--frobnicate"),
        ("plan {} extra", "extra"),
        ("eval {} --repeat 0", "--repeat"),
        ("frobnicate {}", "frobnicate"),
        ("run /nonexistent/job.toml", "/nonexistent/job.toml"),
        ("run /tmp", "not a regular file"),
        ("eval /dev/zero", "not a regular file"),
    ] {
        let file = if args.starts_with("eval") {
            "p.json"
        } else {
            "job.toml"
        };
        let text = if args.starts_with("eval") {
            example("hyq_model_feasible.json")
        } else {
            job.clone()
        };
        let mut c = case(file, text, args, &[needle]);
        c.names_file = false;
        c.args.retain(|a| !a.is_empty());
        if args.ends_with("--output ") {
            c.args.push(String::new());
        }
        out.push(c);
    }
    for (var, value, needle) in [
        ("SLURM_ARRAY_TASK_ID", "abc", "SLURM_ARRAY_TASK_ID"),
        ("SLURM_ARRAY_TASK_ID", "-1", "SLURM_ARRAY_TASK_ID"),
        ("SLURM_ARRAY_TASK_ID", "3", "SLURM_ARRAY_TASK_ID 3"),
        (
            "SLURM_ARRAY_TASK_ID",
            "99999999999999999999999",
            "SLURM_ARRAY_TASK_ID",
        ),
        ("JOB_COMPLETION_INDEX", "x", "JOB_COMPLETION_INDEX"),
        (
            "AWS_BATCH_JOB_ARRAY_INDEX",
            "1.5",
            "AWS_BATCH_JOB_ARRAY_INDEX",
        ),
        ("HQ_TASK_ID", "", "HQ_TASK_ID"),
    ] {
        let mut c = case(
            "job.toml",
            job.clone(),
            "run {} --shard-count 3 --quiet",
            &[needle],
        );
        c.names_file = false;
        c.env.push((var, value.to_string()));
        out.push(c);
    }
    // A file past the size bound.
    let mut c = case("big.json", Vec::new(), "eval {}", &["more than"]);
    c.text = None;
    out.push(c);
    // 4. Model sidecars: every number of the HyQ sidecar mutated, then names, types and
    //    syntax, each used by an eval problem.
    let side = std::fs::read_to_string(repo().join("models/hyq/model.toml")).unwrap();
    let st: toml::Table = toml::from_str(&side).unwrap();
    let mut leaves = Vec::new();
    toml_leaves(&toml::Value::Table(st.clone()), "", "", &mut leaves);
    for (path, key) in &leaves {
        for new in [
            toml::Value::Float(f64::NAN),
            toml::Value::Float(f64::NEG_INFINITY),
            toml::Value::Float(1e300),
            toml::Value::String("7".into()),
        ] {
            let mut c = case(
                "model.toml",
                toml_with(&st, path, new),
                "eval {DIR}/p.json",
                &[key.as_str()],
            );
            c.names_file = true;
            out.push(c);
        }
    }
    for (from, to, needle) in [
        (
            "default = [-0.2, 0.75, -1.5]",
            "default = [nan, 0.75, -1.5]",
            "limb.lf.default[0]",
        ),
        (
            "default = [-0.2, 0.75, -1.5]",
            "default = [-0.2, inf, -1.5]",
            "limb.lf.default[1]",
        ),
        (
            "default = [-0.2, 0.75, -1.5]",
            "default = [-0.2, 0.75, 1e300]",
            "limb.lf.default[2]",
        ),
        (
            "default = [-0.2, 0.75, -1.5]",
            "default = [-0.2, 0.75]",
            "limb.lf.default",
        ),
        (
            "default = [-0.2, 0.75, -1.5]",
            "default = [-0.2, 0.75, -1.5]\nfoot_offset = [0.0, nan, 0.0]",
            "limb.lf.foot_offset[1]",
        ),
        (
            "default = [-0.2, 0.75, -1.5]",
            "default = \"standing\"",
            "default",
        ),
        (
            "[[limb]]",
            "[frozen]\nlf_haa_joint = nan\n\n[[limb]]",
            "frozen.lf_haa_joint",
        ),
        (
            "[[limb]]",
            "[torque_limits.max]\nkfe = 1e300\n\n[[limb]]",
            "torque_limits.max.kfe",
        ),
        (
            "[[limb]]",
            "[torque_limits.min]\nkfe = -inf\n\n[[limb]]",
            "torque_limits.min.kfe",
        ),
        ("trunk = \"trunk\"", "trunk = \"trunkk\"", "trunk"),
        ("foot = \"lf_foot\"", "foot = \"lf_fot\"", "lf_fot"),
        (
            "urdf = \"hyq_no_sensors.urdf\"",
            "urdf = \"missing.urdf\"",
            "missing.urdf",
        ),
        ("[joint_classes]", "[joint_classes", "model.toml"),
    ] {
        assert!(side.contains(from), "{from}");
        let mut c = case(
            "model.toml",
            side.replacen(from, to, 1),
            "eval {DIR}/p.json",
            &[needle],
        );
        c.needles.push("model.toml".into());
        out.push(c);
    }
    out
}

fn listing(dir: &Path) -> Vec<PathBuf> {
    let mut out = Vec::new();
    let mut stack = vec![dir.to_path_buf()];
    while let Some(d) = stack.pop() {
        for e in std::fs::read_dir(&d).unwrap() {
            let p = e.unwrap().path();
            if p.is_dir() {
                stack.push(p.clone());
            }
            out.push(p);
        }
    }
    out.sort();
    out
}

fn snapshot(root: &Path) -> Vec<(PathBuf, Vec<u8>)> {
    listing(root)
        .into_iter()
        .filter(|p| p.is_file())
        .map(|p| {
            let b = std::fs::read(&p).unwrap();
            (p, b)
        })
        .collect()
}

/// Runs one case in its own directory `dir` (the working directory, which must stay as it
/// was); `dataset` is a finished dataset given as `--output` to every `run`, which must stay
/// byte-identical. Returns a failure description.
fn check(i: usize, c: &Case, dir: &Path, dataset: &Path) -> Option<String> {
    let work = dir.join(format!("case-{i}"));
    std::fs::create_dir_all(&work).unwrap();
    let file = work.join(&c.file);
    match &c.text {
        Some(t) => std::fs::write(&file, t).unwrap(),
        None => {
            // Sparse: past the size bound without writing 64 MB.
            let f = std::fs::File::create(&file).unwrap();
            f.set_len(crate::hostile::MAX_FILE + 1).unwrap();
        }
    }
    if c.file == "model.toml" {
        std::fs::copy(
            repo().join("models/hyq/hyq_no_sensors.urdf"),
            work.join("hyq_no_sensors.urdf"),
        )
        .unwrap();
        let mut p: serde_json::Value =
            serde_json::from_str(&example("hyq_model_feasible.json")).unwrap();
        p["model"] = serde_json::json!("model.toml");
        std::fs::write(work.join("p.json"), p.to_string()).unwrap();
    }
    let mut args: Vec<String> = c
        .args
        .iter()
        .map(|a| {
            a.replace("{}", file.to_str().unwrap())
                .replace("{DIR}", work.to_str().unwrap())
        })
        .collect();
    if args[0] == "run" && !args.iter().any(|a| a == "--output") {
        args.push("--output".into());
        args.push(dataset.to_str().unwrap().into());
    }
    let before = listing(&work);
    let env: Vec<(&str, &str)> = c.env.iter().map(|(k, v)| (*k, v.as_str())).collect();
    let o = legfeas(&work, &args, &env);
    let show = |why: &str| {
        let head: String = o.stderr.chars().take(400).collect();
        Some(format!(
            "case {i} ({} {:?} {:?}): {why}: exit {:?} in {:.1} s: {head}",
            c.file,
            args.iter()
                .map(|a| a.chars().take(60).collect::<String>())
                .collect::<Vec<_>>(),
            c.env,
            o.code,
            o.elapsed.as_secs_f64()
        ))
    };
    if o.code != Some(2) {
        return show("not exit 2");
    }
    if o.stderr.contains("panicked") || o.stderr.contains("RUST_BACKTRACE") {
        return show("a panic");
    }
    if !o.stdout.is_empty() {
        return show("an answer on stdout");
    }
    if o.stderr.len() > 4000 {
        return show("a message longer than 4000 bytes");
    }
    if c.names_file && !o.stderr.contains(&c.file) {
        return show("the file is not named");
    }
    for n in &c.needles {
        if !o.stderr.contains(n.as_str()) {
            return show(&format!("'{n}' is not named"));
        }
    }
    if listing(&work) != before {
        return show("the working directory changed");
    }
    let _ = std::fs::remove_dir_all(&work);
    None
}

pub const MAX_FILE: u64 = legfeas::bounds::MAX_FILE_BYTES;

#[test]
fn four_hundred_bad_inputs_exit_2_naming_file_and_key() {
    let dir = tmp("bad");
    // A finished dataset that every bad `run` is pointed at.
    let dataset = dir.join("dataset");
    let o = legfeas(
        &dir,
        &[
            "run".into(),
            repo()
                .join("jobs/hyq_payload_knee.toml")
                .to_str()
                .unwrap()
                .into(),
            "--quiet".into(),
            "--output".into(),
            dataset.to_str().unwrap().into(),
        ],
        &[],
    );
    assert_eq!(o.code, Some(0), "{}", o.stderr);
    let before = snapshot(&dataset);
    let cases = cases();
    assert!(cases.len() >= 400, "only {} cases", cases.len());
    let started = Instant::now();
    let failures = std::sync::Mutex::new(Vec::new());
    let next = std::sync::atomic::AtomicUsize::new(0);
    let slowest = std::sync::Mutex::new(Duration::ZERO);
    std::thread::scope(|s| {
        for _ in 0..2 {
            s.spawn(|| loop {
                let i = next.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
                if i >= cases.len() {
                    break;
                }
                let t = Instant::now();
                if let Some(f) = check(i, &cases[i], &dir, &dataset) {
                    failures.lock().unwrap().push(f);
                }
                let e = t.elapsed();
                let mut m = slowest.lock().unwrap();
                *m = (*m).max(e);
            });
        }
    });
    let failures = failures.into_inner().unwrap();
    assert!(
        failures.is_empty(),
        "{} of {} cases failed:\n{}",
        failures.len(),
        cases.len(),
        failures.join("\n")
    );
    assert!(snapshot(&dataset) == before, "the existing dataset changed");
    eprintln!(
        "hostile: {} bad inputs, all exit 2, in {:.1} s (slowest {:.2} s)",
        cases.len(),
        started.elapsed().as_secs_f64(),
        slowest.into_inner().unwrap().as_secs_f64()
    );
    let _ = std::fs::remove_dir_all(&dir);
}

/// Valid but extreme inputs finish within 30 s with a status (no hang, no refusal).
#[test]
fn extreme_valid_inputs_finish_with_a_status() {
    let dir = tmp("extreme");
    let model: serde_json::Value =
        serde_json::from_str(&example("hyq_model_feasible.json")).unwrap();
    let sip: serde_json::Value = serde_json::from_str(&example("hyq_global_sip.json")).unwrap();
    let mut grid = sip.clone();
    let g = grid.as_object_mut().unwrap();
    g.remove("directions");
    g.insert("method".into(), serde_json::json!("grid"));
    g.insert("resolution".into(), serde_json::json!(1e-4));
    let mut edges = model.clone();
    edges["friction"] = serde_json::json!({"model": "pyramid_outer", "edges": 64});
    let mut tight = model.clone();
    tight["tolerance"] =
        serde_json::json!({"area": 0.0, "area_rel": 0.0, "distance": 0.0, "max_solves": 100000});
    let fwp: serde_json::Value = serde_json::from_str(&example("hyq_fwp.json")).unwrap();
    let mut big_fwp = fwp.clone();
    big_fwp["friction"] = serde_json::json!({"model": "pyramid_outer", "edges": 64});
    let n = fwp["contacts"].as_array().unwrap().len();
    let six: Vec<serde_json::Value> = (0..6)
        .map(|i| {
            let mut c = fwp["contacts"][i % n].clone();
            c["position"][0] =
                serde_json::json!(c["position"][0].as_f64().unwrap() + 0.01 * i as f64);
            c
        })
        .collect();
    big_fwp["contacts"] = serde_json::json!(six);
    let cases: Vec<(&str, String, &str)> = vec![
        (
            "slow cycle",
            r#"{"kind": "limit_cycle", "stance_times": [0.1], "parameters": {"apex_height": 10, "dt": 5e-5}}"#.into(),
            "not_converged",
        ),
        (
            "diverging cycle",
            r#"{"kind": "limit_cycle", "stance_times": [0.1], "parameters": {"mass": 0.1, "radius_of_gyration": 0.001}}"#.into(),
            "diverged",
        ),
        ("fine grid", grid.to_string(), "too_many_samples"),
        ("64-edge pyramids", edges.to_string(), "\"status\""),
        ("no tolerance", tight.to_string(), "\"status\""),
        ("6 contacts of 64-edge pyramids", big_fwp.to_string(), "too_many_vertices"),
    ];
    for (what, text, status) in cases {
        let p = dir.join("p.json");
        std::fs::write(&p, text).unwrap();
        let o = legfeas(&dir, &["eval".into(), p.to_str().unwrap().into()], &[]);
        assert_eq!(o.code, Some(0), "{what}: {}", o.stderr);
        assert!(o.elapsed < LIMIT, "{what}");
        assert!(o.stdout.contains(status), "{what}: no {status}");
    }
}

/// A UTF-8 byte-order mark (what some Windows editors write) is accepted by `eval` and by
/// jobs alike, with the same answer as without it.
#[test]
fn byte_order_marks_are_accepted() {
    let dir = tmp("bom");
    for (name, args) in [
        ("hyq_model_feasible.json", vec!["eval"]),
        ("hyq_payload_knee.toml", vec!["plan"]),
    ] {
        let mut answers = Vec::new();
        for bom in [false, true] {
            let p = dir.join(name);
            let mut bytes = if bom {
                vec![0xef, 0xbb, 0xbf]
            } else {
                Vec::new()
            };
            bytes.extend(example(name).into_bytes());
            std::fs::write(&p, bytes).unwrap();
            let mut a: Vec<String> = args.iter().map(|s| s.to_string()).collect();
            a.push(p.to_str().unwrap().into());
            let o = legfeas(&dir, &a, &[]);
            assert_eq!(o.code, Some(0), "{name} (BOM {bom}): {}", o.stderr);
            answers.push(o.stdout);
        }
        assert_eq!(answers[0], answers[1], "{name}");
    }
}

/// −0 and 0 in every numeric field of the quick examples: valid or refused (exit 0 or 2),
/// never a panic, a signal or a hang; an answer is JSON with a status.
#[test]
fn zeros_in_every_field_answer_or_refuse() {
    let dir = tmp("zeros");
    let mut n = 0;
    for f in QUICK_JSON {
        let v: serde_json::Value = serde_json::from_str(&example(f)).unwrap();
        let mut leaves = Vec::new();
        json_leaves(&v, "", "", &mut leaves);
        for (path, _) in &leaves {
            for raw in ["-0.0", "0"] {
                let p = dir.join("p.json");
                std::fs::write(&p, json_with(&v, path, raw)).unwrap();
                let o = legfeas(&dir, &["eval".into(), p.to_str().unwrap().into()], &[]);
                let what = format!("{f} {path} = {raw}");
                assert!(
                    matches!(o.code, Some(0) | Some(2)),
                    "{what}: {:?} {}",
                    o.code,
                    o.stderr
                );
                assert!(!o.stderr.contains("panicked"), "{what}: {}", o.stderr);
                if o.code == Some(0) {
                    let a: serde_json::Value = serde_json::from_str(&o.stdout).unwrap();
                    assert!(
                        a.get("status").is_some() || a.get("cycles").is_some(),
                        "{what}: no status"
                    );
                }
                n += 1;
            }
        }
    }
    assert!(n > 200, "{n}");
}

fn copy_dir(from: &Path, to: &Path) {
    std::fs::create_dir_all(to).unwrap();
    for e in std::fs::read_dir(from).unwrap() {
        let p = e.unwrap().path();
        let q = to.join(p.file_name().unwrap());
        if p.is_dir() {
            copy_dir(&p, &q);
        } else {
            std::fs::copy(&p, &q).unwrap();
        }
    }
}

/// A pid that is not running (a child that has exited and been reaped).
fn dead_pid() -> u32 {
    let mut c = Command::new("true").spawn().unwrap();
    let pid = c.id();
    c.wait().unwrap();
    pid
}

/// Every state a kill (or a full disk) can leave in an output is recovered from by the next
/// run: the rows equal an uninterrupted run's, and nothing a reader would pick up, nor any
/// temporary, is left behind.
#[test]
fn every_kill_state_is_recovered() {
    let dir = tmp("states");
    let job = repo().join("jobs/hyq_payload_knee.toml");
    let run = |out: &Path| {
        legfeas(
            &dir,
            &[
                "run".into(),
                job.to_str().unwrap().into(),
                "--quiet".into(),
                "--threads".into(),
                "2".into(),
                "--output".into(),
                out.to_str().unwrap().into(),
            ],
            &[],
        )
    };
    let reference = dir.join("reference");
    let o = run(&reference);
    assert_eq!(o.code, Some(0), "{}", o.stderr);
    let want = crate::batch::table_rows(&reference, "regions");
    let host = std::fs::read_to_string("/proc/sys/kernel/hostname")
        .unwrap()
        .trim()
        .to_string();
    let manifest = |out: &Path| out.join("manifest/shard-0-of-1.jsonl");
    let drop_last_line = |out: &Path| {
        let t = std::fs::read_to_string(manifest(out)).unwrap();
        let mut lines: Vec<&str> = t.lines().collect();
        lines.pop();
        std::fs::write(manifest(out), lines.join("\n") + "\n").unwrap();
    };
    type Inject<'a> = Box<dyn Fn(&Path) + 'a>;
    let states: Vec<(&str, Inject)> = vec![
        (
            "empty lock",
            Box::new(|o| std::fs::write(o.join(".lock/shard-0-of-1"), "").unwrap()),
        ),
        (
            "garbage lock",
            Box::new(|o| {
                std::fs::write(o.join(".lock/shard-0-of-1"), "hello lock file\n").unwrap()
            }),
        ),
        (
            "lock of a dead run",
            Box::new(|o| {
                std::fs::write(
                    o.join(".lock/shard-0-of-1"),
                    format!("{} {host}", dead_pid()),
                )
                .unwrap()
            }),
        ),
        (
            "torn manifest line",
            Box::new(|o| {
                drop_last_line(o);
                let mut t = std::fs::read(manifest(o)).unwrap();
                t.extend_from_slice(b"{\"chunk\": 7, \"fingerpr");
                std::fs::write(manifest(o), t).unwrap();
            }),
        ),
        (
            "part not yet in the manifest",
            Box::new(|o| drop_last_line(o)),
        ),
        (
            "manifest line without its part",
            Box::new(|o| {
                // Part names follow the groups the run chose: remove the last one written.
                let mut parts: Vec<_> = std::fs::read_dir(o.join("regions"))
                    .unwrap()
                    .map(|e| e.unwrap().path())
                    .collect();
                parts.sort();
                std::fs::remove_file(parts.last().unwrap()).unwrap()
            }),
        ),
        (
            "stray staging file",
            Box::new(|o| {
                drop_last_line(o);
                std::fs::create_dir_all(o.join(".staging/shard-0-of-1")).unwrap();
                std::fs::write(
                    o.join(".staging/shard-0-of-1/part-0000007.parquet.tmp"),
                    b"PAR1 half a part",
                )
                .unwrap();
            }),
        ),
        (
            "job.json written, job.toml not",
            Box::new(|o| std::fs::remove_file(o.join("job.toml")).unwrap()),
        ),
        (
            "temporaries of a dead run",
            Box::new(|o| {
                let p = dead_pid();
                std::fs::write(o.join(format!("job.toml.{p}.tmp")), b"schema_ver").unwrap();
                std::fs::write(
                    o.join(format!(".lock/.shard-0-of-1.{p}.tmp")),
                    format!("{p} {host}"),
                )
                .unwrap();
                std::fs::write(o.join(format!(".lock/.shard-0-of-1.stale.{p}")), b"").unwrap();
            }),
        ),
    ];
    // States of a fresh output: killed while job.json was being written.
    let fresh: Vec<(&str, Inject)> = vec![
        (
            "half-written job.json in a fresh output",
            Box::new(|o| {
                for d in ["regions", "manifest", ".staging", ".lock"] {
                    std::fs::create_dir_all(o.join(d)).unwrap();
                }
                std::fs::write(
                    o.join(format!("job.json.{}.tmp", dead_pid())),
                    b"{\"name\": \"hyq_pay",
                )
                .unwrap();
            }),
        ),
        (
            "empty lock in a fresh output",
            Box::new(|o| {
                std::fs::create_dir_all(o.join(".lock")).unwrap();
                std::fs::write(o.join(".lock/shard-0-of-1"), "").unwrap();
            }),
        ),
    ];
    let check = |what: &str, out: &Path| {
        let o = run(out);
        assert_eq!(o.code, Some(0), "{what}: {}", o.stderr);
        assert!(
            crate::batch::table_rows(out, "regions") == want,
            "{what}: rows differ"
        );
        for p in listing(out) {
            let rel = p.strip_prefix(out).unwrap().to_string_lossy().to_string();
            let ok = rel == "job.json"
                || rel == "job.toml"
                || ["regions", "manifest", ".staging", ".lock"].contains(&rel.as_str())
                || rel.starts_with("regions/part-") && rel.ends_with(".parquet")
                || rel == "manifest/shard-0-of-1.jsonl";
            assert!(ok, "{what}: stray {rel}");
        }
        assert_eq!(
            std::fs::read_to_string(out.join("job.toml")).unwrap(),
            example("hyq_payload_knee.toml"),
            "{what}: job.toml"
        );
    };
    for (what, inject) in &states {
        let out = dir.join(what.replace(' ', "-"));
        copy_dir(&reference, &out);
        // A finished dataset has no `.lock` or `.staging` folder; a killed run leaves them.
        for d in [".lock", ".staging"] {
            std::fs::create_dir_all(out.join(d)).unwrap();
        }
        inject(&out);
        check(what, &out);
        assert!(
            !out.join(".lock").exists() && !out.join(".staging").exists(),
            "{what}"
        );
    }
    for (what, inject) in &fresh {
        let out = dir.join(what.replace(' ', "-"));
        inject(&out);
        check(what, &out);
    }
    // A lock held by a live run is respected.
    let out = dir.join("live");
    copy_dir(&reference, &out);
    std::fs::create_dir_all(out.join(".lock")).unwrap();
    std::fs::write(
        out.join(".lock/shard-0-of-1"),
        format!("{} {host}", std::process::id()),
    )
    .unwrap();
    let before = snapshot(&out);
    let o = run(&out);
    assert_eq!(o.code, Some(2), "{}", o.stderr);
    assert!(o.stderr.contains("held by another run"), "{}", o.stderr);
    assert!(snapshot(&out) == before);
}

/// The README's table of ranges and bounds is the code's (`src/bounds.rs`).
#[test]
fn readme_states_the_bounds_in_force() {
    use legfeas::bounds::*;
    let readme = std::fs::read_to_string(repo().join("README.md")).unwrap();
    let section = &readme[readme.find("## Accepted input and its bounds").unwrap()..];
    let section = &section[..section[3..].find("\n## ").unwrap()];
    let mut ranges = vec![
        POSITION,
        ANGLE,
        TILT,
        MU,
        MASS,
        PAYLOAD,
        GRAVITY,
        FORCE,
        FORCE_CAP,
        TORQUE,
        JACOBIAN,
        NORMAL,
        FACTOR,
        JOINT_POSITION,
        WRENCH,
        STANCE_TIME,
        FD_EPSILON,
        SOLE,
    ];
    ranges.extend(legfeas::cycle::PARAMETER_RANGES);
    ranges.push(legfeas::cycle::BEZIER_RANGE);
    for r in ranges {
        assert!(
            section.contains(&r.describe()),
            "README lacks {}",
            r.describe()
        );
    }
    for (name, v) in [
        ("MAX_FILE_BYTES", MAX_FILE_BYTES.to_string()),
        ("MAX_TASKS", MAX_TASKS.to_string()),
        ("MAX_CHUNKS", MAX_CHUNKS.to_string()),
        ("MAX_CHUNK_SIZE", MAX_CHUNK_SIZE.to_string()),
        ("MAX_JOB_SAMPLES", MAX_JOB_SAMPLES.to_string()),
        ("MAX_FRICTION_EDGES", format!("3 … {MAX_FRICTION_EDGES}")),
        ("MAX_CONTACTS", MAX_CONTACTS.to_string()),
        ("MAX_LIMB_DOF", MAX_LIMB_DOF.to_string()),
        ("MAX_WRENCHES", MAX_WRENCHES.to_string()),
        ("MAX_SOLVES", MAX_SOLVES.to_string()),
        ("MAX_DIRECTIONS", MAX_DIRECTIONS.to_string()),
        ("MAX_SIP_ITERATIONS", MAX_SIP_ITERATIONS.to_string()),
        ("MAX_SIP_WORK", show(MAX_SIP_WORK)),
        ("MAX_SAMPLES", MAX_SAMPLES.to_string()),
        ("MAX_GLOBAL_SAMPLES", show(MAX_GLOBAL_SAMPLES)),
        ("MAX_HEIGHTS", MAX_HEIGHTS.to_string()),
        ("MAX_STANCE_TIMES", MAX_STANCE_TIMES.to_string()),
        ("MAX_CYCLE_WORK", MAX_CYCLE_WORK.to_string()),
        ("MAX_CYCLE_STEPS", MAX_CYCLE_STEPS.to_string()),
        ("MAX_CYCLE_INTEGRATIONS", MAX_CYCLE_INTEGRATIONS.to_string()),
        ("MAX_WRENCH_CANDIDATES", MAX_WRENCH_CANDIDATES.to_string()),
        ("MAX_FWP_CONTACTS", MAX_FWP_CONTACTS.to_string()),
        ("MAX_LIMBS", MAX_LIMBS.to_string()),
        ("MAX_SOLE_POINTS", format!("| {MAX_SOLE_POINTS} |")),
        ("ECHO_CHARS", ECHO_CHARS.to_string()),
        ("MAX_LIMB_JOINTS", MAX_LIMB_JOINTS.to_string()),
        ("MAX_DD_RAYS", MAX_DD_RAYS.to_string()),
        (
            "MAX_XML_NODES / MAX_XML_DEPTH",
            format!("{MAX_XML_NODES} / {MAX_XML_DEPTH}"),
        ),
    ] {
        assert!(section.contains(&v), "README lacks {name} = {v}");
    }
}

/// A changed job pointed at an existing dataset is refused with the differences, shortened
/// (a 200 000-value axis is not quoted in full), and the dataset is untouched.
#[test]
fn a_changed_job_is_refused_in_a_short_message() {
    let dir = tmp("changed");
    let out = dir.join("out");
    let job = dir.join("job.toml");
    let text = example("hyq_payload_knee.toml");
    std::fs::write(&job, &text).unwrap();
    let args = |j: &Path| -> Vec<String> {
        vec![
            "run".into(),
            j.to_str().unwrap().into(),
            "--quiet".into(),
            "--output".into(),
            out.to_str().unwrap().into(),
        ]
    };
    let o = legfeas(&dir, &args(&job), &[]);
    assert_eq!(o.code, Some(0), "{}", o.stderr);
    let before = snapshot(&out);
    let long: Vec<String> = (0..200_000)
        .map(|i| format!("{}", i as f64 * 1e-3))
        .collect();
    let changed = text.replacen(
        "[axes]",
        &format!("[axes]\n\"feet.dx\" = [{}]", long.join(", ")),
        1,
    );
    std::fs::write(&job, changed).unwrap();
    let o = legfeas(&dir, &args(&job), &[]);
    assert_eq!(o.code, Some(2), "{}", &o.stderr[..o.stderr.len().min(500)]);
    assert!(
        o.stderr.contains("axes.feet.dx added"),
        "{}",
        &o.stderr[..o.stderr.len().min(500)]
    );
    assert!(o.stderr.len() < 1000, "{} bytes", o.stderr.len());
    assert!(snapshot(&out) == before);
}
