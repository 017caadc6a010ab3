//! `legfeas eval` as a user runs it: a subprocess, JSON on stdout, messages on stderr.

use crate::common::repo;
use std::process::Command;

fn run(args: &[&str]) -> (i32, String, String) {
    let out = Command::new(env!("CARGO_BIN_EXE_legfeas"))
        .args(args)
        .current_dir(repo())
        .output()
        .unwrap();
    (
        out.status.code().unwrap_or(-1),
        String::from_utf8_lossy(&out.stdout).into_owned(),
        String::from_utf8_lossy(&out.stderr).into_owned(),
    )
}

fn run_text(text: &str) -> (i32, String, String) {
    // One scratch folder per call (tests run in parallel), removed afterwards.
    static CALLS: std::sync::atomic::AtomicUsize = std::sync::atomic::AtomicUsize::new(0);
    let n = CALLS.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
    let dir = crate::common::TempDir::new(&format!("cli-{n}"));
    let path = dir.join("problem.json");
    std::fs::write(&path, text).unwrap();
    run(&["eval", path.to_str().unwrap()])
}

#[test]
fn example_problem_and_timing() {
    let (code, out, err) = run(&["eval", "--repeat", "5", "jobs/hyq_feasible.json"]);
    assert_eq!(code, 0, "{err}");
    let v: serde_json::Value = serde_json::from_str(&out).unwrap();
    assert_eq!(v["status"], "ok");
    assert_eq!(v["timing"]["runs"], 5);
    assert!(v["timing"]["median_us"].as_f64().unwrap() >= v["timing"]["min_us"].as_f64().unwrap());
    for key in [
        "vertices",
        "area",
        "outer_vertices",
        "outer_area",
        "solves",
        "centroid",
        "chebyshev",
        "margin",
    ] {
        assert!(v.get(key).is_some(), "missing {key}");
    }
    assert!(v["margin"].as_f64().unwrap() > 0.0);
}

const GOOD: &str = r#"{"kind": "friction", "mass": 10, "contacts": [
  {"position": [0.3, 0.2, 0], "mu": 0.5}, {"position": [-0.3, 0.2, 0], "mu": 0.5},
  {"position": [0, -0.3, 0], "mu": 0.5}]}"#;

#[test]
fn good_problem_runs() {
    let (code, out, _) = run_text(GOOD);
    assert_eq!(code, 0);
    assert!(out.contains("\"status\": \"ok\""));
}

/// Each bad input exits 2 before any work, with a message naming the field.
#[test]
fn bad_input_is_named() {
    let cases: Vec<(String, &str)> = vec![
        ("{not json".into(), "not valid JSON"),
        (GOOD.replace("\"mass\": 10", "\"mass\": 10, \"colour\": 1"), "unknown field `colour`"),
        (GOOD.replace("\"mu\": 0.5}, {\"position\": [-0.3", "\"mu\": -0.5}, {\"position\": [-0.3"), "contacts[0].mu"),
        (GOOD.replace("[0.3, 0.2, 0], \"mu\"", "[0.3, 0.2, 0], \"normal\": [0, 0, 0], \"mu\""), "contacts[0].normal"),
        (GOOD.replace("\"mass\": 10", "\"mass\": -1"), "mass"),
        (GOOD.replacen("\"mu\": 0.5", "\"mu\": NaN", 1), "contacts[0].mu: is NaN"),
        (GOOD.replacen("[0.3, 0.2, 0]", "[0.3, -Infinity, 0]", 1), "contacts[0].position[1]: is -Infinity"),
        (GOOD.replace("\"kind\": \"friction\"", "\"kind\": \"feasible\""), "contacts[0].actuation"),
        (GOOD.replace("\"kind\": \"friction\"", "\"kind\": \"squares\""), "kind"),
        (GOOD.replace("[0.3, 0.2, 0]", "[0.3, 0.2]"), "contacts[0].position"),
        (r#"{"kind": "friction", "mass": 10, "contacts": []}"#.into(), "contacts"),
        (GOOD.replace("\"mass\": 10", "\"mass\": 10, \"friction\": {\"model\": \"pyramid_outer\", \"edges\": 2}"), "friction.edges"),
        (GOOD.replace("\"mass\": 10", "\"mass\": 10, \"tolerance\": {\"area\": -1}"), "tolerance.area"),
        (GOOD.replace("\"mass\": 10", "\"mass\": 10, \"tolerance\": {\"method\": \"shadow\"}"), "tolerance.method: unknown projection method \"shadow\"; use \"parametric\" or \"iterative\""),
        (
            r#"{"kind": "actuation", "mass": 10, "contacts": [{"position": [0, 0, 0], "mu": 0.5,
               "actuation": {"jacobian": [[1, 0], [0, 1]], "torque_max": [1, 1]}}]}"#.into(),
            "contacts[0].actuation.jacobian",
        ),
        (
            r#"{"kind": "actuation", "mass": 10, "contacts": [{"position": [0, 0, 0], "mu": 0.5,
               "actuation": {"jacobian": [[1, 0], [0, 1], [0, 0]], "torque_max": [1, 1, 1]}}]}"#.into(),
            "contacts[0].actuation.torque_max",
        ),
        (
            r#"{"kind": "actuation", "mass": 10, "contacts": [{"position": [0, 0, 0], "mu": 0.5,
               "actuation": {"jacobian": [[1, 0], [0, 1], [0, 0]], "torque_max": [1, 1], "torque_min": [0, 2]}}]}"#.into(),
            "contacts[0].actuation.torque_min[1]",
        ),
    ];
    for (text, needle) in cases {
        let (code, out, err) = run_text(&text);
        assert_eq!(code, 2, "{text}\n{out}{err}");
        assert!(out.is_empty());
        assert!(err.contains(needle), "expected '{needle}' in: {err}");
    }
    let (code, _, err) = run(&["eval", "no/such/file.json"]);
    assert_eq!(code, 2);
    assert!(err.contains("no/such/file.json"));
}

#[test]
fn numeric_outcomes_are_answers() {
    // Unbounded and empty regions exit 0 with their status.
    let (code, out, _) = run(&[
        "eval",
        "tests/reference/shared/friction_ladder4_mu10.problem.json",
    ]);
    assert_eq!(code, 0);
    assert!(out.contains("\"status\": \"unbounded\"") && out.contains("\"rays\""));
    let heavy = GOOD.replace(
        "\"mass\": 10",
        "\"mass\": 10, \"external_force\": [100, 0, 0]",
    );
    let (code, out, _) = run_text(&heavy);
    assert_eq!(code, 0);
    assert!(out.contains("\"status\": \"empty\""));
}

#[test]
fn model_problems() {
    let (code, out, err) = run(&["eval", "jobs/hyq_model_feasible.json"]);
    assert_eq!(code, 0, "{err}");
    let v: serde_json::Value = serde_json::from_str(&out).unwrap();
    assert_eq!(v["status"], "ok");
    assert_eq!(v["model"], "hyq");
    for key in [
        "joint_positions",
        "com",
        "mass",
        "torque_limits",
        "margin",
        "ik",
    ] {
        assert!(v.get(key).is_some(), "missing {key}");
    }
    let (code, out, _) = run(&[
        "eval",
        "tests/reference/shared/kinematics_hyq_standing.problem.json",
    ]);
    assert_eq!(code, 0);
    assert!(out.contains("\"foot_position\""));
}

#[test]
fn model_problem_bad_input_is_named() {
    let good = std::fs::read_to_string(repo().join("jobs/hyq_model_feasible.json")).unwrap();
    for (text, needle) in [
        (
            good.replace("\"model\": \"hyq\"", "\"model\": \"hyk\""),
            "did you mean \"hyq\"",
        ),
        (
            good.replace("\"limb\": \"lf\"", "\"limb\": \"lff\""),
            "contacts[0].limb",
        ),
        (
            good.replace("\"kfe\": 0.35", "\"kfee\": 0.35"),
            "overrides.torque_scale.kfee",
        ),
        (
            good.replace("\"torque_scale\"", "\"torque_scal\""),
            "unknown field `torque_scal`",
        ),
        (
            good.replace("\"limb\": \"rf\"", "\"limb\": \"lf\""),
            "contacts[1].limb",
        ),
        (
            good.replace("\"mass\": 30.0", "\"mass\": -30.0"),
            "payload.mass",
        ),
        (
            good.replace("\"rpy\": [0.0, 0.05, 0.0]", "\"rpy\": [0.0, NaN, 0.0]"),
            "trunk.rpy[1]: is NaN",
        ),
    ] {
        let (code, out, err) = run_text(&text);
        assert_eq!(code, 2, "{out}{err}");
        assert!(err.contains(needle), "expected '{needle}' in: {err}");
    }
    let k = r#"{"kind": "kinematics", "model": "hyq", "joint_positions": {"lf_kfe": 0.1}}"#;
    let (code, _, err) = run_text(k);
    assert_eq!(code, 2);
    assert!(
        err.contains("joint_positions.lf_kfe") && err.contains("did you mean \"lf_kfe_joint\""),
        "{err}"
    );
}

/// A model given by the path of its sidecar, relative to the problem file.
#[test]
fn model_by_path() {
    let dir = crate::common::TempDir::new("model");
    std::fs::create_dir_all(dir.join("robot")).unwrap();
    for f in ["model.toml", "hyq_no_sensors.urdf"] {
        std::fs::copy(repo().join("models/hyq").join(f), dir.join("robot").join(f)).unwrap();
    }
    let text = std::fs::read_to_string(repo().join("jobs/hyq_model_feasible.json"))
        .unwrap()
        .replace("\"model\": \"hyq\"", "\"model\": \"robot/model.toml\"");
    std::fs::write(dir.join("p.json"), &text).unwrap();
    let (code, out, err) = run(&["eval", dir.join("p.json").to_str().unwrap()]);
    assert_eq!(code, 0, "{err}");
    let (_, shipped_out, _) = run(&["eval", "jobs/hyq_model_feasible.json"]);
    assert_eq!(out, shipped_out);
    std::fs::remove_file(dir.join("robot/hyq_no_sensors.urdf")).unwrap();
    let (code, _, err) = run(&["eval", dir.join("p.json").to_str().unwrap()]);
    assert_eq!(code, 2);
    assert!(err.contains("hyq_no_sensors.urdf"), "{err}");
}

#[test]
fn limit_cycle_problems() {
    let (code, out, err) = run(&["eval", "jobs/limit_cycle_sweep.json"]);
    assert_eq!(code, 0, "{err}");
    let v: serde_json::Value = serde_json::from_str(&out).unwrap();
    let cycles = v["cycles"].as_array().unwrap();
    assert_eq!(cycles.len(), 11);
    for c in cycles {
        for key in [
            "stance_time",
            "status",
            "theta0",
            "theta_dot0",
            "amplitudes",
            "residual",
            "cost",
            "eigenvalues",
            "max_abs_eigenvalue",
            "pitch_determinant",
            "conservation",
            "stable",
        ] {
            assert!(c.get(key).is_some(), "missing {key}");
        }
        assert_eq!(c["status"], "converged");
        assert!(c["max_abs_eigenvalue"].as_f64().unwrap() > 1.0);
        assert!(c["jacobian_fd_max_difference"].as_f64().unwrap() < 1e-6);
    }
    for (text, needle) in [
        (
            r#"{"kind": "limit_cycle", "stance_times": []}"#,
            "stance_times",
        ),
        (
            r#"{"kind": "limit_cycle", "stance_times": [0.1], "parameters": {"radius_of_gyration": 0}}"#,
            "parameters.radius_of_gyration",
        ),
        (
            r#"{"kind": "limit_cycle", "stance_times": [0.1], "parameters": {"mas": 80}}"#,
            "unknown field `mas`",
        ),
        (
            r#"{"kind": "limit_cycle", "stance_times": [-0.1]}"#,
            "stance_times[0]",
        ),
    ] {
        let (code, _, err) = run_text(text);
        assert_eq!(code, 2);
        assert!(err.contains(needle), "expected '{needle}' in: {err}");
    }
}

#[test]
fn global_region_problems() {
    let (code, out, err) = run(&["eval", "jobs/hyq_global_sip.json"]);
    assert_eq!(code, 0, "{err}");
    let v: serde_json::Value = serde_json::from_str(&out).unwrap();
    assert_eq!(v["status"], "ok");
    // 32 directions to start with, refined until the bounds' gap is 0.5 % of the area.
    assert!(v["directions"].as_array().unwrap().len() > 32);
    let (area, inner, outer) = (
        v["area"].as_f64().unwrap(),
        v["area_inner"].as_f64().unwrap(),
        v["area_outer"].as_f64().unwrap(),
    );
    assert!(area > 0.05 && inner <= area && area <= outer && outer - inner <= 0.005 * area);
    // The hull (the thesis's G) claims more than the region, which is not convex.
    assert!(v["hull_area"].as_f64().unwrap() > area);
    assert!(v["local_regions"].as_u64().unwrap() >= 32);
    let good = std::fs::read_to_string(repo().join("jobs/hyq_global_sip.json")).unwrap();
    let trace = good
        .replace("\"method\": \"sip\"", "\"method\": \"trace\"")
        .replace(
            "\"directions\": 32",
            "\"resolution\": 0.005, \"epsilon\": 1e-4",
        );
    assert_ne!(trace, good);
    // The trace of the same region (a second method) agrees with SIP's to 0.5 %.
    let (code, out, err) = run_text(&trace);
    assert_eq!(code, 0, "{err}");
    let t: serde_json::Value = serde_json::from_str(&out).unwrap();
    assert_eq!(t["status"], "ok");
    let ta = t["area"].as_f64().unwrap();
    assert!(
        (ta - area).abs() <= 0.005 * area,
        "trace {ta} vs sip {area}"
    );
    let c = &t["samples_count"];
    assert!(c["feasible"].as_u64().unwrap() > 0 && c["total"].as_u64() > c["feasible"].as_u64());
    for (text, needle) in [
        (
            good.replace("\"method\": \"sip\"", "\"method\": \"delaunay\""),
            "unknown method \"delaunay\"",
        ),
        (
            good.replace("\"method\": \"sip\"", "\"method\": \"grid\""),
            "directions: \"directions\" is not a setting of method \"grid\"",
        ),
        (
            good.replace("\"trunk\": {", "\"heights\": [0.5, 0.6], \"trunk\": {"),
            "belongs to kind \"volume\"",
        ),
        (
            good.replace("\"kind\": \"global_region\"", "\"kind\": \"volume\""),
            "a volume needs \"heights\"",
        ),
        (
            good.replace("\"directions\": 32", "\"directions\": 2"),
            "directions",
        ),
        (
            good.replace("\"height\": 0.58", "\"hieght\": 0.58"),
            "unknown field `hieght`",
        ),
        (
            good.replace("\"region\": \"feasible\"", "\"region\": \"friction\""),
            "region",
        ),
        (
            good.replace("\"method\": \"sip\"", "\"method\": \"trace\""),
            "directions: \"directions\" is not a setting of method \"trace\"",
        ),
        (
            trace.replace("\"resolution\": 0.005", "\"resolution\": 1e300"),
            "resolution: 1e300: the lattice spacing is in [1e-4, 10] m",
        ),
        (
            trace.replace("\"epsilon\": 1e-4", "\"epsilon\": 0.01"),
            "epsilon: 0.01: the crossing tolerance must be below the resolution",
        ),
        (
            trace.replace("\"epsilon\": 1e-4", "\"epsilon\": 1e-4, \"samples\": 10"),
            "samples: \"samples\" is not a setting of method \"trace\"",
        ),
    ] {
        let (code, _, err) = run_text(&text);
        assert_eq!(code, 2);
        assert!(err.contains(needle), "expected '{needle}' in: {err}");
    }
}

/// The Voronoi and volume examples: statuses, sample counts that add up, slices in order
/// with the unreachable heights named, and a hull volume between the prisms' bounds.
#[test]
fn voronoi_and_volume_examples() {
    let (code, out, err) = run(&["eval", "jobs/hyq_global_voronoi.json"]);
    assert_eq!(code, 0, "{err}");
    let v: serde_json::Value = serde_json::from_str(&out).unwrap();
    assert_eq!(v["status"], "ok");
    assert_eq!(v["method"], "voronoi");
    let c = &v["samples_count"];
    let sum: u64 = ["feasible", "outside", "unreachable", "empty", "failed"]
        .iter()
        .map(|k| c[k].as_u64().unwrap())
        .sum();
    // The 200 samples and the points along the domain's edges of the boundary refinement.
    let total = c["total"].as_u64().unwrap();
    assert!(total > 200, "{total}");
    assert_eq!(sum, total);
    assert!(v["area"].as_f64().unwrap() > 0.1);
    let (code, out, err) = run(&["eval", "jobs/hyq_volume.json"]);
    assert_eq!(code, 0, "{err}");
    let v: serde_json::Value = serde_json::from_str(&out).unwrap();
    let slices = v["slices"].as_array().unwrap();
    assert_eq!(slices.len(), 10);
    assert_eq!(slices[3]["height"].as_f64().unwrap(), 0.6);
    assert_eq!(slices[9]["status"], "ik_failure");
    assert_eq!(slices[0]["status"], "ok");
    let vol = v["volume"].as_f64().unwrap();
    let max_area = slices
        .iter()
        .map(|s| s["area"].as_f64().unwrap())
        .fold(0.0, f64::max);
    assert!(vol > 0.0 && vol < max_area * 0.45, "{vol}");
    assert!(!v["hull"]["faces"].as_array().unwrap().is_empty());
}

/// The FWP example: a statically feasible wrench rates above 0, a CoM outside the support
/// triangle and a load beyond the torque limits below 0; bad input is named.
#[test]
fn fwp_problems() {
    let (code, out, err) = run(&["eval", "jobs/hyq_fwp.json"]);
    assert_eq!(code, 0, "{err}");
    let v: serde_json::Value = serde_json::from_str(&out).unwrap();
    assert_eq!(v["status"], "ok");
    assert!(v["n_vertices"].as_u64().unwrap() > 100);
    let f: Vec<f64> = v["factors"]
        .as_array()
        .unwrap()
        .iter()
        .map(|x| x.as_f64().unwrap())
        .collect();
    assert!(
        f[0] > 0.0 && f[1] < 0.0 && f[2] < 0.0 && f[3] > 0.0,
        "{f:?}"
    );
    assert!(v.get("vertices").is_none());
    // The Chebyshev centre (from the face form) rates the same wrenches with the same signs.
    let cheb = std::fs::read_to_string(repo().join("jobs/hyq_fwp.json"))
        .unwrap()
        .replace("\"vertex_mean\"", "\"chebyshev\"");
    let (code, out, err) =
        run_text(&cheb.replace("\"centre\"", "\"with_face_form\": true, \"centre\""));
    assert_eq!(code, 0, "{err}");
    let c: serde_json::Value = serde_json::from_str(&out).unwrap();
    assert_eq!(c["centre"], "chebyshev");
    let fc: Vec<f64> = c["factors"]
        .as_array()
        .unwrap()
        .iter()
        .map(|x| x.as_f64().unwrap())
        .collect();
    for (a, b) in f.iter().zip(&fc) {
        assert_eq!(a.signum(), b.signum(), "{f:?} {fc:?}");
    }
    assert!(!c["face_form"]["inequalities"]
        .as_array()
        .unwrap()
        .is_empty());
    let good = std::fs::read_to_string(repo().join("jobs/hyq_fwp.json")).unwrap();
    for (text, needle) in [
        (
            good.replace("\"vertex_mean\"", "\"middle\""),
            "unknown centre",
        ),
        (
            good.replace("\"pyramid_outer\"", "\"cone\""),
            "polyhedral friction model",
        ),
        (
            good.replacen("\"actuation\"", "\"actuaton\"", 1),
            "unknown field `actuaton`",
        ),
    ] {
        let (code, _, err) = run_text(&text);
        assert_eq!(code, 2, "{needle}");
        assert!(err.contains(needle), "expected '{needle}' in: {err}");
    }
}

/// `legfeas bench`: a table and a JSON report with machine, version and commit, one entry
/// per selected workload with 1- and 2-thread figures; an existing report is never
/// overwritten; a filter that matches nothing is an error.
#[test]
fn bench_command() {
    let dir = crate::common::TempDir::new("bench");
    std::fs::create_dir_all(&dir).unwrap();
    let json = dir.join("b.json");
    let j = json.to_str().unwrap();
    let (code, out, err) = run(&["bench", "--quick", "--filter", "3_legs", "--json", j]);
    assert_eq!(code, 0, "{err}");
    assert!(
        out.contains("| friction_3_legs | 1 |") && out.contains("items/s"),
        "{out}"
    );
    let v: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&json).unwrap()).unwrap();
    assert!(v["machine"]["logical_cores"].as_u64().unwrap() >= 1);
    assert_eq!(v["legfeas_version"], env!("CARGO_PKG_VERSION"));
    assert!(v["commit"].is_string());
    let w = v["workloads"].as_array().unwrap();
    assert_eq!(w.len(), 3);
    for x in w {
        let f = x["figures"].as_array().unwrap();
        assert_eq!(f.len(), 2);
        for fig in f {
            let (lo, med, hi) = (
                fig["min_us"].as_f64().unwrap(),
                fig["median_us"].as_f64().unwrap(),
                fig["max_us"].as_f64().unwrap(),
            );
            assert!(0.0 < lo && lo <= med && med <= hi);
            let ips = fig["items_per_second"].as_f64().unwrap();
            assert!((ips * med / 1e6 - 1.0).abs() < 1e-9);
            // The threads' CPU time per item: positive, and at most the wall time per item
            // times the thread count (with slack for the clocks' granularity).
            if cfg!(unix) {
                let cpu = fig["cpu_us_per_item"].as_f64().unwrap();
                let threads = fig["threads"].as_f64().unwrap();
                assert!(cpu > 0.0 && cpu <= 1.5 * threads * hi, "{fig}");
            }
        }
        assert!(x["scaling"].as_f64().unwrap() > 0.0);
        if cfg!(target_os = "linux") {
            // Scaling by CPU time: the threads' CPU times per item in ratio (positive).
            assert!(x["cpu_scaling"].as_f64().unwrap() > 0.0, "{x}");
            // The machine's steal time (all its CPUs') over wall time × threads.
            let cores = v["machine"]["logical_cores"].as_f64().unwrap();
            for fig in f {
                let steal = fig["steal"].as_f64().unwrap();
                assert!((0.0..=cores).contains(&steal), "{fig}");
                assert!(fig["waits_per_batch"].as_f64().unwrap() >= 0.0, "{fig}");
            }
        }
    }
    let before = std::fs::read_to_string(&json).unwrap();
    let (code, _, err) = run(&["bench", "--quick", "--filter", "3_legs", "--json", j]);
    assert_eq!(code, 2);
    assert!(err.contains("exists"), "{err}");
    assert_eq!(std::fs::read_to_string(&json).unwrap(), before);
    let (code, _, err) = run(&[
        "bench",
        "--quick",
        "--filter",
        "nothing",
        "--json",
        &format!("{j}.2"),
    ]);
    assert_eq!(code, 2);
    assert!(err.contains("no workload matches"), "{err}");
}

/// The example job's dataset in `dir/data` (the directory made): its path.
fn example_dataset(dir: &std::path::Path) -> String {
    std::fs::create_dir_all(dir).unwrap();
    let data = dir.join("data").to_str().unwrap().to_string();
    let (code, _, err) = run(&[
        "run",
        "jobs/hyq_payload_knee.toml",
        "--quiet",
        "--output",
        &data,
    ]);
    assert_eq!(code, 0, "{err}");
    data
}

/// `legfeas plot`: each figure kind is drawn (SVG text checked for its axes, units and
/// legend; one PNG checked for its header and size); an existing figure is kept without
/// --force; a wrong extension is named.
#[test]
fn plot_figures() {
    let dir = crate::common::TempDir::new("plot");
    let p = |n: &str| dir.join(n).to_str().unwrap().to_string();
    let data = example_dataset(&dir);
    let cases: Vec<(Vec<String>, Vec<&str>)> = vec![
        (
            vec!["regions".into(), "jobs/hyq_model_feasible.json".into()],
            vec![
                "x (m)",
                "y (m)",
                "friction (",
                "actuation (",
                "feasible (",
                "global feasible, SIP",
                "feet (projected",
                "margin",
                "circle",
            ],
        ),
        (
            vec!["volume".into(), "jobs/hyq_volume.json".into()],
            vec![
                "trunk height (m)",
                "area (m²)",
                "volume 0.0",
                "0.45 m",
                "ik_failure",
            ],
        ),
        (
            vec!["cycles".into(), "jobs/limit_cycle_sweep.json".into()],
            vec!["stance time (ms)", "max |λ|", "|λ| = 1"],
        ),
        (
            vec![
                "study".into(),
                data.clone(),
                "--x".into(),
                "payload_kg".into(),
                "--y".into(),
                "area_m2".into(),
                "--lines".into(),
                "torque_scale_kfe".into(),
                "--where".into(),
                "stance_legs=lf,rf,lh,rh".into(),
            ],
            vec![
                "payload_kg",
                "area_m2",
                "torque_scale_kfe = 0.35",
                "torque_scale_kfe = 1",
            ],
        ),
    ];
    for (i, (args, needles)) in cases.iter().enumerate() {
        let out = p(&format!("fig{i}.svg"));
        let mut a: Vec<&str> = vec!["plot"];
        a.extend(args.iter().map(String::as_str));
        a.extend(["--out", &out]);
        let (code, _, err) = run(&a);
        assert_eq!(code, 0, "{args:?}: {err}");
        let svg = std::fs::read_to_string(&out).unwrap();
        assert!(svg.starts_with("<svg"));
        for n in needles {
            assert!(svg.contains(n), "{args:?}: no '{n}' in the figure");
        }
        // Kept without --force.
        let (code, _, err) = run(&a);
        assert_eq!(code, 2);
        assert!(err.contains("exists"), "{err}");
    }
    let png = p("regions.png");
    let (code, _, err) = run(&["plot", "regions", "jobs/hyq_feasible.json", "--out", &png]);
    assert_eq!(code, 0, "{err}");
    let b = std::fs::read(&png).unwrap();
    assert_eq!(&b[..8], b"\x89PNG\r\n\x1a\n");
    let (w, h) = (
        u32::from_be_bytes(b[16..20].try_into().unwrap()),
        u32::from_be_bytes(b[20..24].try_into().unwrap()),
    );
    assert_eq!((w, h), (1080, 720)); // the plot, and the legend panel to its right
    assert!(b.len() > 20_000);
    let (code, _, err) = run(&[
        "plot",
        "regions",
        "jobs/hyq_feasible.json",
        "--out",
        &p("x.pdf"),
    ]);
    assert_eq!(code, 2);
    assert!(err.contains(".svg or .png"), "{err}");
    let (code, _, err) = run(&[
        "plot",
        "study",
        &data,
        "--x",
        "payload",
        "--y",
        "area_m2",
        "--out",
        &p("s.svg"),
    ]);
    assert_eq!(code, 2);
    assert!(err.contains("no column \"payload\""), "{err}");
}

/// Figures that read at a glance (#16 items 9, 11–13): one colour per analysis in every
/// figure, rows named by the inputs that tell them apart, axis units, the filter in the
/// title, mixed lines refused unless `--allow-mixed`, empty results as gap markers, the view
/// kept on the feasible region, no "-0" tick; and the messages of the figure commands.
#[test]
fn figures_read_at_a_glance() {
    let dir = crate::common::TempDir::new("figures");
    let p = |n: &str| dir.join(n).to_str().unwrap().to_string();
    let data = example_dataset(&dir);
    let svg_of = |args: &[&str], name: &str| -> (i32, String, String) {
        let out = p(name);
        let mut a = vec!["plot"];
        a.extend_from_slice(args);
        a.extend(["--out", &out]);
        let (code, _, err) = run(&a);
        (code, std::fs::read_to_string(&out).unwrap_or_default(), err)
    };
    // One colour per analysis (feasible: #FF7F0E, friction: #1F77B4) in regions and rows.
    let (code, regions, err) = svg_of(&["regions", "jobs/hyq_model_feasible.json"], "r.svg");
    assert_eq!(code, 0, "{err}");
    let (code, rows, err) = svg_of(
        &[
            "rows",
            &data,
            "--where",
            "payload_kg=30",
            "--where",
            "torque_scale_kfe=0.6",
        ],
        "rows.svg",
    );
    assert_eq!(code, 0, "{err}");
    for svg in [&regions, &rows] {
        assert!(
            svg.contains("#FF7F0E") && svg.contains("#1F77B4"),
            "fixed colours"
        );
        assert!(!svg.contains(">-0<"), "a -0 tick");
    }
    // Rows named by the input that differs (the stance), the filter in the title.
    assert!(
        rows.contains("feasible: stance_legs=lf,rf,lh"),
        "row labels"
    );
    assert!(
        rows.contains("payload_kg=30, torque_scale_kfe=0.6"),
        "title"
    );
    assert!(
        rows.contains("distance from the CoM to the")
            && rows.contains("the feasible (task 17) region"),
        "the margin names its region"
    );
    // The Go1's actuation region is far larger than its feasible region: kept out of the view.
    let (code, go1, err) = svg_of(&["regions", "docs/figures/go1_feasible.json"], "go1.svg");
    assert_eq!(code, 0, "{err}");
    assert!(
        go1.contains("actuation (") && go1.contains("beyond the view"),
        "zoom"
    );
    // Two stances on one line: refused, naming the column; drawn with --allow-mixed.
    let study = [
        "study",
        &data,
        "--x",
        "payload_kg",
        "--y",
        "margin_m",
        "--lines",
        "torque_scale_kfe",
    ];
    let (code, _, err) = svg_of(&study, "mixed.svg");
    assert_eq!(code, 2);
    assert!(
        err.contains("differ in stance_legs") && err.contains("--allow-mixed"),
        "{err}"
    );
    let mut allowed = study.to_vec();
    allowed.push("--allow-mixed");
    let (code, _, err) = svg_of(&allowed, "allowed.svg");
    assert_eq!(code, 0, "{err}");
    assert!(
        err.contains("warning") && err.contains("stance_legs"),
        "{err}"
    );
    // Units on the axes, the filter in the title, empty regions as gap markers.
    let mut one = study.to_vec();
    one.extend(["--where", "stance_legs=lf,rf,lh"]);
    let (code, chart, err) = svg_of(&one, "one.svg");
    assert_eq!(code, 0, "{err}");
    for needle in [
        "payload (kg)",
        "margin (m)",
        "(stance_legs=lf,rf,lh)",
        "no value: empty",
    ] {
        assert!(chart.contains(needle), "no '{needle}' in the study chart");
    }
    // A limit-cycle dataset, and a folder that is no dataset, are named as such.
    let cycles = p("cycles");
    let (code, _, err) = run(&[
        "run",
        "jobs/bounding_sweep.toml",
        "--quiet",
        "--output",
        &cycles,
    ]);
    assert_eq!(code, 0, "{err}");
    let (code, _, err) = svg_of(&["study", &cycles, "--x", "a", "--y", "b"], "c.svg");
    assert_eq!(code, 2);
    assert!(
        err.contains("limit_cycles table") && err.contains("plot cycles"),
        "{err}"
    );
    let (code, _, err) = svg_of(&["rows", &p(""), "--where", "task_id=0"], "n.svg");
    assert_eq!(code, 2);
    assert!(err.contains("not a legfeas dataset"), "{err}");
    // `plot <kind> --help` describes the argument.
    let (code, help, _) = run(&["plot", "regions", "--help"]);
    assert_eq!(code, 0);
    assert!(help.contains("A region problem file"), "{help}");
}

/// A figure is the same whatever parts hold its rows: a run on two threads groups chunks into
/// parts as they finish, so the parts' order need not be the tasks' (CI once drew the margin
/// of task 47 instead of 17). Two shards write tasks 0–31 and 32–59 in separate parts; renamed
/// so that the later tasks sort first, they must draw the same `plot rows` and `plot study`.
#[test]
fn figures_do_not_depend_on_the_order_of_the_parts() {
    let dir = crate::common::TempDir::new("partorder");
    let (fwd, rev) = (dir.join("fwd").join("data"), dir.join("rev").join("data"));
    for out in [&fwd, &rev] {
        for shard in ["0", "1"] {
            let (code, _, err) = run(&[
                "run",
                "jobs/hyq_payload_knee.toml",
                "--quiet",
                "--output",
                out.to_str().unwrap(),
                "--shard-count",
                "2",
                "--shard-index",
                shard,
            ]);
            assert_eq!(code, 0, "{err}");
        }
    }
    let mut parts: Vec<_> = std::fs::read_dir(rev.join("regions"))
        .unwrap()
        .map(|e| e.unwrap().path())
        .collect();
    parts.sort();
    assert!(parts.len() >= 2, "{parts:?}");
    for (k, p) in parts.iter().rev().enumerate() {
        std::fs::rename(p, p.with_file_name(format!("{k}.parquet"))).unwrap();
    }
    let figure = |data: &std::path::Path, args: &[&str]| -> String {
        let out = data.with_file_name("f.svg");
        let mut a = vec!["plot", args[0], data.to_str().unwrap()];
        a.extend_from_slice(&args[1..]);
        a.extend(["--out", out.to_str().unwrap(), "--force"]);
        let (code, _, err) = run(&a);
        assert_eq!(code, 0, "{args:?}: {err}");
        std::fs::read_to_string(&out).unwrap()
    };
    let rows = [
        "rows",
        "--where",
        "payload_kg=30",
        "--where",
        "torque_scale_kfe=0.6",
    ];
    let study = [
        "study",
        "--x",
        "payload_kg",
        "--y",
        "margin_m",
        "--lines",
        "torque_scale_kfe",
        "--allow-mixed",
    ];
    for args in [&rows[..], &study[..]] {
        let (a, b) = (figure(&fwd, args), figure(&rev, args));
        assert!(
            a == b,
            "{args:?}: the figure follows the order of the parts"
        );
    }
    assert!(figure(&fwd, &rows).contains("the feasible (task 17) region"));
}

/// A model path that does not exist is shown as resolved, with what it is relative to.
#[test]
fn a_missing_model_path_is_shown_resolved() {
    let dir = crate::common::TempDir::new("nomodel");
    std::fs::create_dir_all(dir.join("empty")).unwrap();
    for (model, needles) in [
        (
            "models/nope",
            vec!["no model at", "models/nope", "relative to"],
        ),
        ("x/model.toml", vec!["no model at", "x/model.toml"]),
        ("empty", vec!["has no model.toml"]),
    ] {
        let problem = dir.join("p.json");
        std::fs::write(
            &problem,
            format!("{{\"kind\": \"kinematics\", \"model\": \"{model}\"}}"),
        )
        .unwrap();
        let (code, _, err) = run(&["eval", problem.to_str().unwrap()]);
        assert_eq!(code, 2, "{model}");
        for n in needles {
            assert!(err.contains(n), "{model}: no '{n}' in: {err}");
        }
    }
}

/// One name per analysis kind: the former `"fwp"` is read in problems and jobs alike, with a
/// note naming `"wrench_polytope"`, and answers exactly as the canonical name.
#[test]
fn former_analysis_names_are_read_with_a_note() {
    let dir = crate::common::TempDir::new("alias");
    std::fs::create_dir_all(&dir).unwrap();
    let text = std::fs::read_to_string(repo().join("jobs/hyq_fwp.json")).unwrap();
    assert!(text.contains("\"kind\": \"wrench_polytope\""));
    let old = dir.join("old.json");
    std::fs::write(
        &old,
        text.replace("\"kind\": \"wrench_polytope\"", "\"kind\": \"fwp\""),
    )
    .unwrap();
    let (c1, a, _) = run(&["eval", "jobs/hyq_fwp.json"]);
    let (c2, b, _) = run(&["eval", old.to_str().unwrap()]);
    assert_eq!((c1, c2), (0, 0));
    let mut a: serde_json::Value = serde_json::from_str(&a).unwrap();
    let mut b: serde_json::Value = serde_json::from_str(&b).unwrap();
    assert_eq!(a["kind"], "wrench_polytope");
    assert!(b["note"].as_str().unwrap().contains("\"wrench_polytope\""));
    a.as_object_mut().unwrap().remove("timing");
    b.as_object_mut().unwrap().remove("note");
    assert_eq!(a, b);
    let job = std::fs::read_to_string(repo().join("jobs/hyq_fwp_study.toml")).unwrap();
    assert!(job.contains("kind = \"wrench_polytope\""));
    let j = dir.join("study.toml");
    std::fs::write(
        &j,
        job.replace("kind = \"wrench_polytope\"", "kind = \"fwp\""),
    )
    .unwrap();
    let (code, out, err) = run(&["plan", j.to_str().unwrap()]);
    assert_eq!(code, 0, "{err}");
    assert!(
        err.contains("note:")
            && err.contains("analysis[0].kind")
            && err.contains("\"wrench_polytope\""),
        "{err}"
    );
    assert!(out.contains("analysis   wrench_polytope"), "{out}");
}

/// A reader that closes the pipe early (`legfeas … | head -c 10`) ends the command quietly:
/// exit 0 and nothing on stderr, for an answer larger than a pipe's buffer (a volume's JSON,
/// ~600 kB) and for the short ones.
#[test]
fn a_closed_pipe_ends_quietly() {
    use std::io::Read;
    use std::process::Stdio;
    for args in [
        &["eval", "jobs/hyq_volume.json"][..],
        &["eval", "jobs/hyq_reachable.json"],
        &["plan", "jobs/hyq_payload_knee.toml"],
        &["model", "show", "hyq"],
    ] {
        let mut child = Command::new(env!("CARGO_BIN_EXE_legfeas"))
            .args(args)
            .current_dir(repo())
            .stdout(Stdio::piped())
            .stderr(Stdio::piped())
            .spawn()
            .unwrap();
        let mut head = [0u8; 10];
        child.stdout.take().unwrap().read_exact(&mut head).unwrap();
        // (The read end is dropped here: the rest of the answer meets a closed pipe.)
        let out = child.wait_with_output().unwrap();
        assert_eq!(out.status.code(), Some(0), "{args:?}");
        assert!(
            out.stderr.is_empty(),
            "{args:?}: {}",
            String::from_utf8_lossy(&out.stderr)
        );
    }
}
