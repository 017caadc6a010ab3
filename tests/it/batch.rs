//! The batch engine as users run it: `legfeas plan` / `legfeas run` subprocesses on job
//! files, the Parquet dataset read back with the parquet crate.

use crate::common::repo;
use arrow_array::{
    Array, BooleanArray, Float64Array, ListArray, StringArray, StructArray, UInt32Array,
    UInt64Array,
};
use parquet::arrow::arrow_reader::ParquetRecordBatchReaderBuilder;
use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};

pub(crate) fn bin() -> Command {
    let mut c = Command::new(env!("CARGO_BIN_EXE_legfeas"));
    c.current_dir(repo());
    c
}

pub(crate) fn tmp(name: &str) -> crate::common::TempDir {
    crate::common::TempDir::new(&format!("batch-{name}"))
}

pub(crate) fn run(args: &[&str]) -> (i32, String) {
    let out = bin().args(args).output().unwrap();
    (
        out.status.code().unwrap_or(-1),
        String::from_utf8_lossy(&out.stderr).into_owned(),
    )
}

/// `legfeas run JOB --threads T --quiet --output OUT`.
pub(crate) fn run_job(job: &str, threads: &str, out: &Path) -> (i32, String) {
    run(&[
        "run",
        job,
        "--threads",
        threads,
        "--quiet",
        "--output",
        out.to_str().unwrap(),
    ])
}

/// Runs every shard of `count` of `job` into `out`, one after another, on one thread each.
pub(crate) fn run_shards(job: &str, count: usize, out: &Path) {
    for i in 0..count {
        let (code, err) = run(&[
            "run",
            job,
            "--threads",
            "1",
            "--quiet",
            "--output",
            out.to_str().unwrap(),
            "--shard-index",
            &i.to_string(),
            "--shard-count",
            &count.to_string(),
        ]);
        assert_eq!(code, 0, "shard {i} of {count}: {err}");
    }
}

/// A cell of a row of [`rows`] (`key=value`, floats as their bits in hex).
pub(crate) fn field(r: &str, k: &str) -> String {
    r.split(' ')
        .find_map(|c| c.strip_prefix(&format!("{k}=")).map(str::to_string))
        .unwrap()
}

/// A float cell of a row of [`rows`].
pub(crate) fn num(r: &str, k: &str) -> f64 {
    f64::from_bits(u64::from_str_radix(&field(r, k), 16).unwrap())
}

/// A job of 2048 HyQ tasks (a few seconds in a debug build).
const JOB: &str = r#"
schema_version = 1
name = "crash"

[model]
name = "hyq"
overrides = { torque_scale = { hfe = 0.6 } }

[stance]
trunk_position = [0.0, 0.0, 0.58]
legs = ["lf", "rf", "lh", "rh"]
mu = 0.7

[stance.feet]
lf = [0.37, 0.33, 0.0]
rf = [0.37, -0.33, 0.0]
lh = [-0.37, 0.33, 0.0]
rh = [-0.37, -0.33, 0.0]

[axes]
payload_kg = [0.0, 15.0, 30.0, 45.0]
"torque_scale.kfe" = [1.0, 0.7, 0.5, 0.35]
"feet.lf.dz" = [0.0, 0.1]
legs = [["lf", "rf", "lh", "rh"], ["lf", "rf", "lh"]]

[samples]
n = 32
x = [-0.05, 0.05]
y = [-0.05, 0.05]
seed = 7

[[analysis]]
kind = "feasible"

[run]
chunk_size = 16
"#;

fn write_job(dir: &Path, text: &str) -> PathBuf {
    let p = dir.join("job.toml");
    std::fs::write(&p, text).unwrap();
    p
}

/// Every row of a dataset as text (all columns but the timing), sorted by task and
/// analysis; floats by their bits.
pub(crate) fn rows(root: &Path) -> Vec<String> {
    table_rows(root, "regions")
}

pub fn table_rows(root: &Path, table: &str) -> Vec<String> {
    let mut parts: Vec<PathBuf> = std::fs::read_dir(root.join(table))
        .unwrap()
        .map(|e| e.unwrap().path())
        .collect();
    parts.sort();
    let mut out = Vec::new();
    for p in parts {
        assert_eq!(p.extension().unwrap(), "parquet", "stray file {p:?}");
        let reader = ParquetRecordBatchReaderBuilder::try_new(std::fs::File::open(&p).unwrap())
            .unwrap()
            .build()
            .unwrap();
        for batch in reader {
            let b = batch.unwrap();
            let schema = b.schema();
            for r in 0..b.num_rows() {
                let mut cells = Vec::new();
                for (c, f) in schema.fields().iter().enumerate() {
                    if f.name() == "compute_time_us" {
                        continue;
                    }
                    let a = b.column(c);
                    let cell = if a.is_null(r) {
                        "null".to_string()
                    } else if let Some(x) = a.as_any().downcast_ref::<UInt64Array>() {
                        format!("{:020}", x.value(r))
                    } else if let Some(x) = a.as_any().downcast_ref::<UInt32Array>() {
                        x.value(r).to_string()
                    } else if let Some(x) = a.as_any().downcast_ref::<StringArray>() {
                        x.value(r).to_string()
                    } else if let Some(x) = a.as_any().downcast_ref::<Float64Array>() {
                        format!("{:x}", x.value(r).to_bits())
                    } else if let Some(x) = a.as_any().downcast_ref::<BooleanArray>() {
                        x.value(r).to_string()
                    } else if let Some(x) = a.as_any().downcast_ref::<ListArray>() {
                        let v = x.value(r);
                        let s = v.as_any().downcast_ref::<StructArray>().unwrap();
                        let xs = s.column(0).as_any().downcast_ref::<Float64Array>().unwrap();
                        let ys = s.column(1).as_any().downcast_ref::<Float64Array>().unwrap();
                        (0..xs.len())
                            .map(|i| {
                                format!("{:x}/{:x}", xs.value(i).to_bits(), ys.value(i).to_bits())
                            })
                            .collect::<Vec<_>>()
                            .join(";")
                    } else {
                        panic!("unexpected column type {:?}", f.data_type())
                    };
                    cells.push(format!("{}={}", f.name(), cell));
                }
                out.push(cells.join(" "));
            }
        }
    }
    out.sort();
    out
}

/// Killed with SIGKILL at random moments (at least 20 kills), resumed each time, the run ends
/// with exactly the rows of an uninterrupted run: same ids and values, no duplicates, no
/// partial files. (`hostile::every_kill_state_is_recovered` injects each state a kill can
/// leave, one by one.)
#[test]
fn kill_and_resume_gives_the_uninterrupted_dataset() {
    let dir = tmp("crash");
    let job = write_job(&dir, JOB);
    let reference = dir.join("reference");
    let started = std::time::Instant::now();
    let (code, err) = run_job(job.to_str().unwrap(), "1", &reference);
    assert_eq!(code, 0, "{err}");
    let want = rows(&reference);
    assert_eq!(want.len(), 2048);
    // Kill times spread over the first half of a run on two threads (about a quarter of the
    // one-thread reference), so that kills land mid-run in debug and release builds alike.
    // A dataset that completes before enough kills is checked, then the next round starts
    // from an empty directory.
    let span = (started.elapsed().as_millis() as u64 / 4).max(20);
    // A fixed pseudo-random schedule of kill times (ms).
    let mut s: u64 = 0x2545_F491_4F6C_DD1D;
    let mut kills = 0;
    let mut round = 0;
    while kills < 24 && round < 20 {
        round += 1;
        let out = dir.join(format!("killed-{round}"));
        for _ in 0..40 {
            s ^= s << 13;
            s ^= s >> 7;
            s ^= s << 17;
            let ms = 5 + s % span;
            let mut child = bin()
                .args([
                    "run",
                    job.to_str().unwrap(),
                    "--threads",
                    "2",
                    "--quiet",
                    "--output",
                    out.to_str().unwrap(),
                ])
                .stdout(Stdio::null())
                .stderr(Stdio::null())
                .spawn()
                .unwrap();
            std::thread::sleep(std::time::Duration::from_millis(ms));
            if child.try_wait().unwrap().is_none() {
                child.kill().unwrap(); // SIGKILL
                kills += 1;
                child.wait().unwrap();
            } else if child.wait().unwrap().success() {
                break; // finished: the dataset is complete
            }
        }
        let (code, err) = run_job(job.to_str().unwrap(), "2", &out);
        assert_eq!(code, 0, "{err}");
        let got = rows(&out);
        assert_eq!(got.len(), want.len(), "row count");
        assert!(got == want, "rows differ from the uninterrupted run");
        let mut ids: Vec<&str> = got.iter().map(|r| &r[..30]).collect();
        ids.dedup();
        assert_eq!(ids.len(), 2048, "duplicated task ids");
    }
    assert!(
        kills >= 20,
        "only {kills} runs were still going when killed"
    );
}

/// 1 and 2 threads, and 3 shards merged into one directory, give identical rows.
#[test]
fn threads_and_shards_agree() {
    let dir = tmp("det");
    let job = write_job(&dir, &JOB.replace("n = 32", "n = 2"));
    let one = dir.join("one");
    let two = dir.join("two");
    let shards = dir.join("shards");
    for (d, t) in [(&one, "1"), (&two, "2")] {
        let (code, err) = run(&[
            "run",
            job.to_str().unwrap(),
            "--threads",
            t,
            "--quiet",
            "--output",
            d.to_str().unwrap(),
        ]);
        assert_eq!(code, 0, "{err}");
    }
    run_shards(job.to_str().unwrap(), 3, &shards);
    let a = rows(&one);
    assert_eq!(a.len(), 128);
    assert!(a == rows(&two));
    assert!(a == rows(&shards));
    // The shard index can come from a scheduler's array variable.
    let env = dir.join("env");
    for i in 0..2 {
        let out = bin()
            .args([
                "run",
                job.to_str().unwrap(),
                "--quiet",
                "--output",
                env.to_str().unwrap(),
                "--shard-count",
                "2",
            ])
            .env("SLURM_ARRAY_TASK_ID", i.to_string())
            .output()
            .unwrap();
        assert!(out.status.success());
    }
    assert!(a == rows(&env));
}

fn snapshot(root: &Path) -> Vec<(PathBuf, Vec<u8>)> {
    let mut out = Vec::new();
    let mut stack = vec![root.to_path_buf()];
    while let Some(d) = stack.pop() {
        for e in std::fs::read_dir(&d).unwrap() {
            let p = e.unwrap().path();
            if p.is_dir() {
                stack.push(p);
            } else {
                out.push((p.clone(), std::fs::read(&p).unwrap()));
            }
        }
    }
    out.sort();
    out
}

pub(crate) const SMALL: &str = r#"
schema_version = 1
name = "small"

[model]
name = "hyq"

[stance]
trunk_position = [0.0, 0.0, 0.58]
legs = ["lf", "rf", "lh", "rh"]
mu = 0.7

[stance.feet]
lf = [0.37, 0.33, 0.0]
rf = [0.37, -0.33, 0.0]
lh = [-0.37, 0.33, 0.0]
rh = [-0.37, -0.33, 0.0]

[axes]
payload_kg = [0.0, 20.0]
"torque_scale.kfe" = [1.0, 0.5]

[[analysis]]
kind = "feasible"
"#;

/// Malformed or wrong job files fail before any work with exit 2 and a message naming the
/// file, the key and the fix; the results already in the output directory are untouched.
#[test]
fn bad_jobs_are_rejected_before_any_work() {
    let dir = tmp("bad");
    let good = write_job(&dir, SMALL);
    let out = dir.join("out");
    let (code, err) = run(&[
        "run",
        good.to_str().unwrap(),
        "--quiet",
        "--output",
        out.to_str().unwrap(),
    ]);
    assert_eq!(code, 0, "{err}");
    let before = snapshot(&out);
    let cases: Vec<(String, &str)> = vec![
        (SMALL.replace("[model]", "[model"), "fix the TOML syntax"),
        (SMALL.replace("name = \"small\"", "name = \"small\"\ncolour = 3"), "unknown field `colour`"),
        (SMALL.replace("mu = 0.7", "mu = \"high\""), "stance.mu"),
        (SMALL.replace("[model]\nname = \"hyq\"", "[model]"), "missing field `name`"),
        (SMALL.replace("name = \"hyq\"", "name = \"hyk\""), "did you mean \"hyq\""),
        (SMALL.replace("\"torque_scale.kfe\"", "\"torque_scale.kfee\""), "did you mean \"kfe\""),
        (SMALL.replace("payload_kg = [0.0, 20.0]", "payload_kg = []"), "empty axis"),
        (SMALL.replace("mu = 0.7", "mu = -0.7"), "stance.mu"),
        (SMALL.replace("payload_kg = [0.0, 20.0]", "mu = [0.5, -0.2]"), "axes.\"mu\"[1]"),
        (
            format!(
                "{}\n[samples]\nn = 10000000\nx = [0.0, 0.1]\ny = [0.0, 0.1]\n",
                SMALL.replace("payload_kg = [0.0, 20.0]", "payload_kg = [0.0, 20.0]\n\"trunk.x\" = [0.0, 0.1, 0.2, 0.3, 0.4, 0.5, 0.6, 0.7, 0.8, 0.9]\n\"trunk.y\" = [0.0, 0.1, 0.2, 0.3, 0.4, 0.5, 0.6, 0.7, 0.8, 0.9]\n\"trunk.z\" = [0.5, 0.51, 0.52, 0.53, 0.54, 0.55, 0.56, 0.57, 0.58, 0.59]")
            ),
            "more than run.max_tasks",
        ),
        (SMALL.replace("schema_version = 1", "schema_version = 7"), "schema_version"),
        (SMALL.replace("legs = [\"lf\", \"rf\", \"lh\", \"rh\"]", "legs = [\"lf\", \"rf\", \"lh\", \"rx\"]"), "stance.legs"),
        (SMALL.replace("rh = [-0.37, -0.33, 0.0]", ""), "has no foothold"),
        (SMALL.replace("kind = \"feasible\"", "kind = \"feasibel\""), "analysis[0].kind"),
        (SMALL.replace("[[analysis]]\nkind = \"feasible\"", ""), "no analysis"),
        (SMALL.replace("mu = 0.7", "mu = 0.7\nfriction = \"pyramid\""), "stance.friction"),
        (format!("{SMALL}\n[run]\nchunk_size = 0\n"), "run.chunk_size"),
        (format!("{SMALL}\n[samples]\nn = 0\nx = [0.0, 0.1]\ny = [0.0, 0.1]\n"), "samples.n"),
        (format!("{SMALL}\n[samples]\nn = 4\nx = [0.1, 0.0]\ny = [0.0, 0.1]\n"), "samples"),
        (SMALL.replace("payload_kg = [0.0, 20.0]", "\"trunk.height\" = [0.5]"), "unknown parameter \"trunk.height\""),
        (SMALL.replace("payload_kg = [0.0, 20.0]", "payload_kg = [0.0, \"heavy\"]"), "axes.\"payload_kg\"[1]"),
        (SMALL.replace("payload_kg = [0.0, 20.0]", "\"mass_scale.trunkk\" = [1.0, 1.1]"), "did you mean \"trunk\""),
        (SMALL.replace("payload_kg = [0.0, 20.0]", "payload_kg = [0.0, nan]"), "not finite"),
        (SMALL.replace("[model]\nname = \"hyq\"", "[model]\nname = \"hyq\"\noverrides = { torque_max = { lf_kfe = 10.0 } }"), "overrides.torque_max.lf_kfe"),
        (SMALL.replace("payload_kg = [0.0, 20.0]", "legs = [[\"lf\", \"lf\"]]"), "listed twice"),
        (format!("{SMALL}\n[[points]]\npayload_kg = 5.0\n"), "also an axis"),
        (SMALL.replace("name = \"hyq\"", "name = \"no/such/model.toml\""), "model.name"),
        (SMALL.replace("kind = \"feasible\"", "kind = \"global_region\""), "analysis[0].method"),
        (SMALL.replace("kind = \"feasible\"", "kind = \"global_region\"\nmethod = \"delaunay\""), "analysis[0].method"),
        (SMALL.replace("kind = \"feasible\"", "kind = \"global_region\"\nmethod = \"sip\"\nsamples = 30"), "analysis[0].samples"),
        (SMALL.replace("kind = \"feasible\"", "kind = \"volume\"\nmethod = \"sip\""), "analysis[0].heights"),
        (SMALL.replace("kind = \"feasible\"", "kind = \"feasible\"\nmethod = \"sip\""), "analysis[0].method: unknown field `method`, expected `tolerance` or `solver`; remove it or fix its spelling; \"method\" is a setting of kind \"global_region\" or \"volume\", not of \"feasible\""),
        (SMALL.replace("kind = \"feasible\"", "kind = \"volume\"\nmethod = \"grid\"\nheights = { from = 0.6, to = 0.5, step = 0.1 }"), "analysis[0].heights"),
        (format!("{SMALL}\n[[analysis]]\nkind = \"feasible\"\n"), "a second \"feasible\" analysis"),
        // Sizes past their bounds (bounds::MAX_AXIS_VALUES, MAX_POINTS), before the grid.
        (SMALL.replace("payload_kg = [0.0, 20.0]", &format!("payload_kg = [{}0.0]", "0.0, ".repeat(1_000_000))), "axes.\"payload_kg\": 1000001 values; an axis has at most 1000000"),
        (format!("points = [{}{{}}]\n{SMALL}", "{}, ".repeat(1_000_000)), "points: 1000001 [[points]]; a job has at most 1000000"),
    ];
    assert!(cases.len() >= 20);
    for (i, (text, needle)) in cases.iter().enumerate() {
        let job = dir.join(format!("bad{i}.toml"));
        std::fs::write(&job, text).unwrap();
        let (code, err) = run(&[
            "run",
            job.to_str().unwrap(),
            "--quiet",
            "--output",
            out.to_str().unwrap(),
        ]);
        assert_eq!(code, 2, "case {i}: {err}");
        assert!(
            err.contains(&format!("bad{i}.toml")),
            "case {i}: file not named: {err}"
        );
        assert!(
            err.contains(needle),
            "case {i}: expected '{needle}' in: {err}"
        );
        let (code, _) = run(&["plan", job.to_str().unwrap()]);
        assert_eq!(code, 2, "plan, case {i}");
    }
    // A valid job of a different content cannot write into the results of another job.
    let other = dir.join("other.toml");
    std::fs::write(
        &other,
        SMALL.replace("payload_kg = [0.0, 20.0]", "payload_kg = [0.0, 25.0]"),
    )
    .unwrap();
    let (code, err) = run(&[
        "run",
        other.to_str().unwrap(),
        "--quiet",
        "--output",
        out.to_str().unwrap(),
    ]);
    assert_eq!(code, 2);
    assert!(
        err.contains("holds the results of another job") && err.contains("axes.payload_kg changed"),
        "{err}"
    );
    // A directory that is not a legfeas output is never written into.
    let foreign = dir.join("foreign");
    std::fs::create_dir_all(&foreign).unwrap();
    std::fs::write(foreign.join("thesis.tex"), "mine").unwrap();
    let (code, err) = run(&[
        "run",
        good.to_str().unwrap(),
        "--quiet",
        "--output",
        foreign.to_str().unwrap(),
    ]);
    assert_eq!(code, 2);
    assert!(err.contains("not a legfeas output"), "{err}");
    assert_eq!(std::fs::read_dir(&foreign).unwrap().count(), 1);
    assert_eq!(snapshot(&out), before, "existing results were modified");
    // Asked explicitly, the other job replaces them.
    let (code, err) = run(&[
        "run",
        other.to_str().unwrap(),
        "--quiet",
        "--restart",
        "--output",
        out.to_str().unwrap(),
    ]);
    assert_eq!(code, 0, "{err}");
    assert_eq!(rows(&out).len(), 4);
}

/// A second run on the same shard of an output is refused while the first holds it.
#[test]
fn a_lock_stops_two_runs() {
    let dir = tmp("lock");
    let job = write_job(&dir, SMALL);
    let out = dir.join("out");
    let (code, _) = run(&[
        "run",
        job.to_str().unwrap(),
        "--quiet",
        "--output",
        out.to_str().unwrap(),
    ]);
    assert_eq!(code, 0);
    // Pretend this test process is a live run holding shard 0 of 1.
    let host = std::fs::read_to_string("/proc/sys/kernel/hostname").unwrap_or_default();
    std::fs::create_dir_all(out.join(".lock")).unwrap();
    std::fs::write(
        out.join(".lock/shard-0-of-1"),
        format!("{} {}", std::process::id(), host.trim()),
    )
    .unwrap();
    let (code, err) = run(&[
        "run",
        job.to_str().unwrap(),
        "--quiet",
        "--output",
        out.to_str().unwrap(),
    ]);
    assert_eq!(code, 2);
    assert!(err.contains("held by another run"), "{err}");
    // A stale lock (a dead pid) is taken over.
    std::fs::write(
        out.join(".lock/shard-0-of-1"),
        format!("999999999 {}", host.trim()),
    )
    .unwrap();
    let (code, err) = run(&[
        "run",
        job.to_str().unwrap(),
        "--quiet",
        "--output",
        out.to_str().unwrap(),
    ]);
    assert_eq!(code, 0, "{err}");
}

#[test]
fn plan_prints_what_would_run() {
    let out = bin()
        .args(["plan", "jobs/hyq_payload_knee.toml"])
        .output()
        .unwrap();
    assert!(out.status.success());
    let text = String::from_utf8(out.stdout).unwrap();
    for needle in [
        "tasks      60",
        "payload_kg × 6",
        "torque_scale.kfe × 5",
        "legs × 2",
        "analysis   feasible",
        "chunks     8 (up to 8 tasks each",
        "trunk at (0, 0, 0.58) m",
        "(2 rows per task)",
    ] {
        assert!(text.contains(needle), "'{needle}' not in:\n{text}");
    }
}

/// The values in the dataset are those of `legfeas eval` on the same stance.
#[test]
fn dataset_values_match_eval() {
    let dir = tmp("values");
    let job = write_job(&dir, SMALL);
    let out = dir.join("out");
    let (code, err) = run(&[
        "run",
        job.to_str().unwrap(),
        "--quiet",
        "--output",
        out.to_str().unwrap(),
    ]);
    assert_eq!(code, 0, "{err}");
    let problem = serde_json::json!({
        "kind": "feasible", "model": "hyq",
        "overrides": {"torque_scale": {"kfe": 0.5}},
        "trunk": {"position": [0.0, 0.0, 0.58]},
        "payload": {"mass": 20.0},
        "contacts": [
            {"limb": "lf", "position": [0.37, 0.33, 0.0], "mu": 0.7},
            {"limb": "rf", "position": [0.37, -0.33, 0.0], "mu": 0.7},
            {"limb": "lh", "position": [-0.37, 0.33, 0.0], "mu": 0.7},
            {"limb": "rh", "position": [-0.37, -0.33, 0.0], "mu": 0.7}
        ]
    });
    let p = dir.join("p.json");
    std::fs::write(&p, problem.to_string()).unwrap();
    let o = bin().args(["eval", p.to_str().unwrap()]).output().unwrap();
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    // Task 3 = payload 20 (index 1) × kfe 0.5 (index 1).
    let row = rows(&out)
        .into_iter()
        .find(|r| r.starts_with("task_id=00000000000000000003"))
        .unwrap();
    let area = v["area"].as_f64().unwrap();
    assert!(
        row.contains(&format!("area_m2={:x}", area.to_bits())),
        "{row}\narea {area}"
    );
    assert!(row.contains(&format!(
        "n_vertices={}",
        v["vertices"].as_array().unwrap().len()
    )));
}

/// A limit-cycle job: one row per parameter set and stance time, with the values of
/// `cycle::solve` for those parameters; sharded runs give the same rows; bad cycle jobs are
/// named.
#[test]
fn limit_cycle_jobs() {
    let dir = tmp("cycles");
    let job = dir.join("job.toml");
    std::fs::copy(repo().join("jobs/bounding_sweep.toml"), &job).unwrap();
    let out = dir.join("out");
    let (code, err) = run(&[
        "run",
        job.to_str().unwrap(),
        "--quiet",
        "--output",
        out.to_str().unwrap(),
    ]);
    assert_eq!(code, 0, "{err}");
    let got = table_rows(&out, "limit_cycles");
    assert_eq!(got.len(), 66);
    // Task 0: com_offset 0.0 (first axis by key), radius 0.35, stance time 0.05.
    let p = legfeas::cycle::BoundingParams {
        com_offset: 0.0,
        radius_of_gyration: 0.35,
        ..Default::default()
    };
    let s = legfeas::cycle::solve(&p, 0.05);
    let row = &got[0];
    assert!(
        row.contains(&format!(
            "max_abs_eigenvalue={:x}",
            s.max_abs_eigenvalue.to_bits()
        )),
        "{row}"
    );
    assert!(row.contains("status=converged") && row.contains("stable=false"));
    let sharded = dir.join("sharded");
    for i in 0..2 {
        let (code, err) = run(&[
            "run",
            job.to_str().unwrap(),
            "--quiet",
            "--output",
            sharded.to_str().unwrap(),
            "--shard-index",
            &i.to_string(),
            "--shard-count",
            "2",
        ]);
        assert_eq!(code, 0, "{err}");
    }
    assert!(table_rows(&sharded, "limit_cycles") == got);
    let base = std::fs::read_to_string(&job).unwrap();
    for (text, needle) in [
        (
            base.replace("\"cycle.com_offset\"", "\"cycle.com_ofset\""),
            "unknown parameter \"cycle.com_ofset\"",
        ),
        (
            base.replace(
                "kind = \"limit_cycle\"",
                "kind = \"limit_cycle\"\n[[analysis]]\nkind = \"feasible\"",
            ),
            "a limit-cycle job has exactly",
        ),
        (
            base.replace("stance_times = [0.05,", "stance_times = [-0.05,"),
            "cycle.stance_times[0]",
        ),
        (
            base.replace(
                "parameters = { mass = 80.0 }",
                "parameters = { mass = -80.0 }",
            ),
            "cycle.parameters.mass",
        ),
        (
            base.replace("[0.35, 0.40, 0.45]", "[0.35, 0.0]"),
            "axes.\"cycle.radius_of_gyration\"",
        ),
        (
            format!("{base}\n[model]\nname = \"hyq\"\n"),
            "no [model], [stance] or [samples]",
        ),
    ] {
        let bad = dir.join("bad.toml");
        std::fs::write(&bad, text).unwrap();
        let (code, err) = run(&[
            "run",
            bad.to_str().unwrap(),
            "--quiet",
            "--output",
            out.to_str().unwrap(),
        ]);
        assert_eq!(code, 2, "{err}");
        assert!(err.contains(needle), "expected '{needle}' in: {err}");
    }
}

/// A manifest line torn by a kill is ignored, and the lines after it are read.
#[test]
fn torn_manifest_lines_are_ignored() {
    let dir = tmp("torn");
    let job = write_job(
        &dir,
        &SMALL.replace("[[analysis]]", "[run]\nchunk_size = 1\n\n[[analysis]]"),
    );
    let out = dir.join("out");
    // A manifest of two lines: the first chunk alone (a run stopped after it), then the rest.
    let plan = legfeas::app::plan_job(&job).unwrap();
    let opts = legfeas::app::RunOptions {
        threads: 1,
        shard: legfeas::store::Shard { index: 0, count: 1 },
        output: Some(out.clone()),
        restart: false,
    };
    assert!(legfeas::app::run_plan(&plan, &opts, &StopAt::new(2)).is_err());
    let (code, _) = run(&[
        "run",
        job.to_str().unwrap(),
        "--quiet",
        "--output",
        out.to_str().unwrap(),
    ]);
    assert_eq!(code, 0);
    let want = rows(&out);
    // Keep the first line (one chunk), tear the second, drop the rest, and remove every part
    // but the first line's.
    let m = out.join("manifest/shard-0-of-1.jsonl");
    let text = std::fs::read_to_string(&m).unwrap();
    let lines: Vec<&str> = text.lines().collect();
    assert!(lines.len() >= 2, "{text}");
    std::fs::write(&m, format!("{}\n{}", lines[0], &lines[1][..10])).unwrap();
    let first: serde_json::Value = serde_json::from_str(lines[0]).unwrap();
    let keep = legfeas::store::part_name(
        first["chunk"].as_u64().unwrap(),
        first["chunk"].as_u64().unwrap(),
    );
    for e in std::fs::read_dir(out.join("regions")).unwrap() {
        let p = e.unwrap().path();
        if p.file_name().unwrap().to_str().unwrap() != keep {
            std::fs::remove_file(p).unwrap();
        }
    }
    let (code, err) = run(&[
        "run",
        job.to_str().unwrap(),
        "--quiet",
        "--output",
        out.to_str().unwrap(),
    ]);
    assert_eq!(code, 0, "{err}");
    assert!(rows(&out) == want);
    // Every chunk is finished once more; the torn line is ignored, the lines after it read.
    let after = std::fs::read_to_string(&m).unwrap();
    assert!(
        after.lines().nth(1).is_some_and(|l| l.len() == 10),
        "{after}"
    );
    assert_eq!(legfeas::store::finished_chunks(&out).len(), 4, "{after}");
}

/// The global-region study job: 12 global rows and 12 × 7 volume rows; a global row equals
/// the `eval` answer for the same design bit for bit (jobs/hyq_global_sip.json is the task
/// with 30 kg and knee scale 0.35); 1 and 2 threads give the same rows; volumes shrink with
/// the payload.
#[test]
fn global_study_job_matches_eval() {
    let dir = tmp("global");
    let mut sets = Vec::new();
    for t in ["1", "2"] {
        let out = dir.join(format!("t{t}"));
        let (code, err) = run_job("jobs/hyq_global_study.toml", t, &out);
        assert_eq!(code, 0, "{err}");
        sets.push(rows(&out));
    }
    assert!(sets[0] == sets[1], "1 and 2 threads differ");
    let rows = &sets[0];
    assert_eq!(rows.len(), 12 + 12 * 7);
    let bits = |x: f64| format!("{:x}", x.to_bits());
    let out = bin()
        .args(["eval", "jobs/hyq_global_sip.json"])
        .output()
        .unwrap();
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    let row = rows
        .iter()
        .find(|r| {
            field(r, "analysis") == "global_feasible"
                && field(r, "payload_kg") == bits(30.0)
                && field(r, "torque_scale_kfe") == bits(0.35)
        })
        .unwrap();
    assert_eq!(field(row, "status"), "ok");
    assert_eq!(field(row, "area_m2"), bits(v["area"].as_f64().unwrap()));
    let volume = |kg: f64| -> f64 {
        let r = rows
            .iter()
            .find(|r| {
                field(r, "analysis") == "volume_feasible"
                    && field(r, "payload_kg") == bits(kg)
                    && field(r, "torque_scale_kfe") == bits(1.0)
            })
            .unwrap();
        num(r, "volume_m3")
    };
    assert!(volume(0.0) > volume(15.0) && volume(15.0) > volume(45.0));
}

/// The wrench-polytope study: for every task the feasibility factor of the static wrench is
/// positive exactly where the CoM is inside the feasible region of the same task (two
/// independent computations: the FWP's vertices and factor LP, the region's projection).
#[test]
fn fwp_factor_sign_matches_the_feasible_margin() {
    let dir = tmp("fwp");
    let out = dir.join("out");
    let (code, err) = run_job("jobs/hyq_fwp_study.toml", "2", &out);
    assert_eq!(code, 0, "{err}");
    let rows = rows(&out);
    assert_eq!(rows.len(), 72);
    let mut checked = 0;
    let mut outside = 0;
    for w in rows
        .iter()
        .filter(|r| field(r, "analysis") == "wrench_polytope")
    {
        assert_eq!(field(w, "status"), "ok");
        let id = field(w, "task_id");
        let f = rows
            .iter()
            .find(|r| field(r, "analysis") == "feasible" && field(r, "task_id") == id)
            .unwrap();
        let (s, margin) = (num(w, "feasibility_factor"), num(f, "margin_m"));
        if margin.abs() > 1e-3 {
            assert_eq!(
                s > 0.0,
                margin > 0.0,
                "task {id}: s = {s}, margin = {margin}"
            );
            checked += 1;
            outside += (margin < 0.0) as usize;
        }
    }
    assert!(checked >= 30 && outside >= 2, "{checked} {outside}");
}

/// Four shards started at the same moment into a fresh directory (as a Slurm array starts
/// them) all run, and together give the single-machine rows.
#[test]
fn shards_started_together_share_one_fresh_output() {
    let dir = tmp("together");
    let job = write_job(&dir, &JOB.replace("n = 32", "n = 2"));
    let one = dir.join("one");
    let (code, err) = run_job(job.to_str().unwrap(), "1", &one);
    assert_eq!(code, 0, "{err}");
    for round in 0..3 {
        let out = dir.join(format!("together-{round}"));
        let children: Vec<_> = (0..4)
            .map(|i| {
                bin()
                    .args([
                        "run",
                        job.to_str().unwrap(),
                        "--shard-index",
                        &i.to_string(),
                        "--shard-count",
                        "4",
                        "--threads",
                        "1",
                        "--quiet",
                        "--output",
                        out.to_str().unwrap(),
                    ])
                    .stderr(Stdio::piped())
                    .spawn()
                    .unwrap()
            })
            .collect();
        for c in children {
            let o = c.wait_with_output().unwrap();
            assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
        }
        assert!(rows(&out) == rows(&one), "round {round}: rows differ");
    }
}

/// The reachable region as a job analysis: one row per task, equal to the `eval` answer for
/// the same stance, and never smaller than the task's global feasible region; its margin is
/// the CoM's signed distance to it (positive: the nominal pose is reachable).
#[test]
fn reachable_region_job_matches_eval() {
    let dir = tmp("reach");
    let job = write_job(
        &dir,
        &SMALL.replace(
            "[[analysis]]\nkind = \"feasible\"",
            "[[analysis]]\nkind = \"reachable_region\"\ndirections = 64\n\n[[analysis]]\nkind = \"global_region\"\nmethod = \"sip\"",
        ),
    );
    let out = dir.join("out");
    let (code, err) = run_job(job.to_str().unwrap(), "2", &out);
    assert_eq!(code, 0, "{err}");
    let rows = rows(&out);
    assert_eq!(rows.len(), 2 * 4);
    let bits = |x: f64| format!("{:x}", x.to_bits());
    for r in rows
        .iter()
        .filter(|r| field(r, "analysis") == "reachable_region")
    {
        assert_eq!(field(r, "status"), "ok");
        assert!(num(r, "margin_m") > 0.0);
        let g = rows
            .iter()
            .find(|g| {
                field(g, "analysis") == "global_feasible"
                    && field(g, "task_id") == field(r, "task_id")
            })
            .unwrap();
        if field(g, "area_m2") != "null" {
            assert!(num(r, "area_m2") > num(g, "area_m2"));
        }
    }
    // The payload-free, full-torque task against eval.
    let text = std::fs::read_to_string(repo().join("jobs/hyq_reachable.json"))
        .unwrap()
        .replace("\"payload\": {\"mass\": 30.0},", "");
    let p = dir.join("p.json");
    std::fs::write(&p, text).unwrap();
    let o = bin().args(["eval", p.to_str().unwrap()]).output().unwrap();
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    let row = rows
        .iter()
        .find(|r| {
            field(r, "analysis") == "reachable_region"
                && field(r, "payload_kg") == bits(0.0)
                && field(r, "torque_scale_kfe") == bits(1.0)
        })
        .unwrap();
    assert_eq!(field(row, "area_m2"), bits(v["area"].as_f64().unwrap()));
}

/// A finished run leaves no empty `.lock` or `.staging` folder; running it again says it is
/// already complete; a run whose every row fails the same way says so with the key to check.
#[test]
fn rerun_says_complete_and_uniform_failures_are_named() {
    let dir = tmp("rerun");
    let out = dir.join("out");
    let job = repo().join("jobs/hyq_payload_knee.toml");
    let args = |o: &Path| -> Vec<String> {
        vec![
            "run".into(),
            job.to_str().unwrap().into(),
            "--output".into(),
            o.to_str().unwrap().into(),
        ]
    };
    let a = bin().args(args(&out)).output().unwrap();
    assert!(a.status.success(), "{}", String::from_utf8_lossy(&a.stderr));
    assert!(!out.join(".lock").exists() && !out.join(".staging").exists());
    let b = bin().args(args(&out)).output().unwrap();
    let err = String::from_utf8_lossy(&b.stderr);
    assert!(
        b.status.success() && err.contains("already complete"),
        "{err}"
    );
    // A filter that matches nothing shows the values the dataset has.
    let p = bin()
        .args([
            "plot",
            "rows",
            out.to_str().unwrap(),
            "--where",
            "payload_kg=7",
            "--out",
        ])
        .arg(dir.join("x.svg"))
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&p.stderr);
    assert!(
        p.status.code() == Some(2)
            && err.contains(
                "--where payload_kg=7: the dataset has payload_kg = 0, 10, 20, 30, 40, 50"
            ),
        "{err}"
    );
    // A JSON problem given to `run` points to `eval`.
    let (code, err) = run(&["run", "jobs/hyq_feasible.json"]);
    assert!(code == 2 && err.contains("legfeas eval FILE"), "{err}");
    // The trunk 5.8 m high instead of 0.58 m: every task is out of reach.
    let text = std::fs::read_to_string(&job).unwrap().replace(
        "trunk_position = [0.0, 0.0, 0.58]",
        "trunk_position = [0.0, 0.0, 5.8]",
    );
    let high = dir.join("high.toml");
    std::fs::write(&high, text).unwrap();
    let c = bin()
        .args([
            "run",
            high.to_str().unwrap(),
            "--output",
            dir.join("out2").to_str().unwrap(),
        ])
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&c.stderr);
    assert!(
        err.contains("all 120 rows are ik_unreachable") && err.contains("trunk_position (metres)"),
        "{err}"
    );
    std::fs::remove_dir_all(&dir).unwrap();
}

/// A progress that says stop when asked the `n`-th time, counting the chunks written.
struct StopAt {
    n: u64,
    asked: std::sync::atomic::AtomicU64,
    done: std::sync::atomic::AtomicU64,
}
impl StopAt {
    fn new(n: u64) -> Self {
        StopAt {
            n,
            asked: Default::default(),
            done: Default::default(),
        }
    }
}
impl legfeas::exec::Progress for StopAt {
    fn chunk_done(&self, _chunk: u64, _counts: &legfeas::exec::Counts) {
        self.done.fetch_add(1, std::sync::atomic::Ordering::SeqCst);
    }
    fn cancelled(&self) -> bool {
        self.asked.fetch_add(1, std::sync::atomic::Ordering::SeqCst) + 1 >= self.n
    }
}

/// A run told to stop by its progress (the Python package's Ctrl-C) stops between chunks
/// with `ExecError::Cancelled`, keeps what it wrote, releases its lock, and the next run
/// resumes to the uninterrupted dataset.
#[test]
fn a_cancelled_run_resumes_to_the_uninterrupted_dataset() {
    let dir = tmp("cancel");
    let job = write_job(&dir, JOB);
    let reference = dir.join("reference");
    let (code, err) = run_job(job.to_str().unwrap(), "1", &reference);
    assert_eq!(code, 0, "{err}");
    let plan = legfeas::app::plan_job(&job).unwrap();
    let out = dir.join("cancelled");
    let opts = legfeas::app::RunOptions {
        threads: 1,
        shard: legfeas::store::Shard { index: 0, count: 1 },
        output: Some(out.clone()),
        restart: false,
    };
    // The first claim is one chunk (to measure the work); the flag is read before each
    // claim: stop when asked the second time, after the first chunk.
    let stop = StopAt::new(2);
    let r = legfeas::app::run_plan(&plan, &opts, &stop);
    assert!(
        matches!(
            r,
            Err(legfeas::Error::Exec(legfeas::exec::ExecError::Cancelled))
        ),
        "{r:?}"
    );
    // What was computed is written: the one chunk, as one group.
    let done = stop.done.load(std::sync::atomic::Ordering::SeqCst);
    let chunks = plan.n_tasks.div_ceil(plan.chunk_size as u64);
    assert_eq!(done, 1, "stopped after {done} of {chunks} chunks");
    assert!(chunks > 1);
    assert!(!out.join(".lock").exists(), "the lock is released");
    let again = legfeas::app::run_plan(&plan, &opts, &legfeas::exec::NoProgress).unwrap();
    assert_eq!(again.skipped, done);
    assert!(
        rows(&out) == rows(&reference),
        "rows differ from the uninterrupted run"
    );
}

/// A part of more than a row group's values (`store::part::ROW_GROUP_BYTES`) is written in
/// row groups, and its rows are those of runs that cut their parts and row groups at other
/// rows (two threads, three shards). (Friction regions: a part is cut after 0.5 s of work,
/// and the job's 10 240 rows take a fraction of that, however loaded the machine, so that
/// one thread writes them as one part.)
#[test]
fn long_parts_are_written_in_row_groups() {
    let dir = tmp("row-groups");
    let job = JOB
        .replace("n = 32", "n = 160")
        .replace("kind = \"feasible\"", "kind = \"friction\"");
    let job = write_job(&dir, &job);
    let (one, two, shards) = (dir.join("one"), dir.join("two"), dir.join("shards"));
    for (out, threads) in [(&one, "1"), (&two, "2")] {
        let (code, err) = run_job(job.to_str().unwrap(), threads, out);
        assert_eq!(code, 0, "{err}");
    }
    run_shards(job.to_str().unwrap(), 3, &shards);
    let mut groups = Vec::new();
    for e in std::fs::read_dir(one.join("regions")).unwrap() {
        let f = std::fs::File::open(e.unwrap().path()).unwrap();
        let r = ParquetRecordBatchReaderBuilder::try_new(f).unwrap();
        let g: Vec<i64> = r
            .metadata()
            .row_groups()
            .iter()
            .map(|g| g.num_rows())
            .collect();
        groups.push(g);
    }
    assert!(
        groups.iter().any(|g| g.len() >= 2),
        "row groups per part: {groups:?}"
    );
    let a = rows(&one);
    assert_eq!(a.len(), 10_240);
    assert_eq!(groups.iter().flatten().sum::<i64>(), 10_240);
    assert!(a == rows(&two), "two threads: other rows");
    assert!(a == rows(&shards), "three shards: other rows");
}

/// Small chunks are written in groups sized by measured work: far fewer part files than
/// chunks, every chunk named once in the manifest, the rows those of one part per chunk
/// (the in-memory sink of the engine, which keeps chunks apart).
#[test]
fn small_chunks_are_written_in_groups() {
    let dir = tmp("groups");
    let job = write_job(&dir, &JOB.replace("chunk_size = 16", "chunk_size = 1"));
    let out = dir.join("out");
    let (code, err) = run_job(job.to_str().unwrap(), "2", &out);
    assert_eq!(code, 0, "{err}");
    let plan = legfeas::app::plan_job(&job).unwrap();
    let chunks = plan.n_tasks.div_ceil(plan.chunk_size as u64);
    let parts = std::fs::read_dir(out.join("regions")).unwrap().count() as u64;
    assert!(parts * 4 < chunks, "{parts} parts for {chunks} chunks");
    let done = legfeas::store::finished_chunks(&out);
    assert_eq!(
        done.len() as u64,
        chunks,
        "every chunk in the manifest once"
    );
    // Each chunk's fingerprint, against its definition: the first 16 bytes of the SHA-256
    // of the job's fingerprint, the chunk and its task range (little-endian u64s).
    let manifest = std::fs::read_to_string(out.join("manifest/shard-0-of-1.jsonl")).unwrap();
    let mut checked = 0;
    for line in manifest.lines() {
        let v: serde_json::Value = serde_json::from_str(line).unwrap();
        let (Some(cs), Some(fps)) = (v["chunks"].as_array(), v["fingerprints"].as_array()) else {
            continue;
        };
        for (c, fp) in cs.iter().zip(fps) {
            let c = c.as_u64().unwrap();
            let (lo, hi) = (
                c * plan.chunk_size as u64,
                ((c + 1) * plan.chunk_size as u64).min(plan.n_tasks),
            );
            let mut bytes = plan.fingerprint.as_bytes().to_vec();
            for x in [c, lo, hi] {
                bytes.extend_from_slice(&x.to_le_bytes());
            }
            let digest = <sha2::Sha256 as sha2::Digest>::digest(&bytes);
            let hex: String = digest[..16].iter().map(|b| format!("{b:02x}")).collect();
            assert_eq!(fp.as_str().unwrap(), hex, "chunk {c}");
            checked += 1;
        }
    }
    assert!(
        checked as u64 > chunks / 2,
        "{checked} fingerprints checked"
    );
    // The same rows as the engine's records chunk by chunk.
    let sink = legfeas::exec::MemorySink::default();
    let all: Vec<u64> = (0..chunks).collect();
    legfeas::exec::run(&plan, &all, 1, &sink, &legfeas::exec::NoProgress).unwrap();
    let mut mem = sink.0.into_inner().unwrap();
    mem.sort_by_key(|(c, _)| *c);
    assert_eq!(mem.len() as u64, chunks);
    let rows_in_memory: usize = mem.iter().map(|(_, r)| r.len()).sum();
    assert_eq!(rows(&out).len(), rows_in_memory);
}

/// A live run of another shard layout writing the same output is refused before any work:
/// its chunks overlap ours.
#[test]
fn another_shard_layout_is_refused() {
    let dir = tmp("layout");
    let job = write_job(&dir, JOB);
    let out = dir.join("out");
    std::fs::create_dir_all(out.join(".lock")).unwrap();
    let host = std::fs::read_to_string("/proc/sys/kernel/hostname")
        .unwrap()
        .trim()
        .to_string();
    // This test's own process is alive: it stands for the other run.
    std::fs::write(
        out.join(".lock/shard-1-of-3"),
        format!("{} {host}", std::process::id()),
    )
    .unwrap();
    let (code, err) = run_job(job.to_str().unwrap(), "1", &out);
    assert_eq!(code, 2, "{err}");
    assert!(err.contains("--shard-count 3"), "{err}");
    assert!(
        !out.join(".lock/shard-0-of-1").exists(),
        "our lock is given back"
    );
    std::fs::remove_file(out.join(".lock/shard-1-of-3")).unwrap();
    let (code, err) = run_job(job.to_str().unwrap(), "1", &out);
    assert_eq!(code, 0, "{err}");
}

/// The claim schedule: one chunk first (to measure), then about CLAIM_SECONDS of work, never
/// more than a share of what is left per thread; a thread writes its group once it holds
/// GROUP_SECONDS of work or GROUP_MAX_ROWS rows.
#[test]
fn claim_schedule() {
    use legfeas::exec::{group_full, Claims, CLAIM_SECONDS, GROUP_MAX_ROWS, GROUP_SECONDS};
    let mut c = Claims::new(1000, 2);
    assert_eq!(c.take(), Some(0..1));
    c.done(1, CLAIM_SECONDS / 128.0); // 128 chunks a claim
    assert_eq!(c.take(), Some(1..129));
    c.done(128, 0.0); // averaged: 256 chunks a claim, but 871 left over 2 threads
    assert_eq!(c.take(), Some(129..347)); // ceil(871 / 4)
    let mut total = 347;
    while let Some(r) = c.take() {
        assert_eq!(
            r.start, total,
            "claims are contiguous and cover every chunk once"
        );
        assert!(!r.is_empty());
        total = r.end;
    }
    assert_eq!(total, 1000);
    // Slow chunks: one at a time, to the last.
    let mut slow = Claims::new(3, 1);
    slow.take();
    slow.done(1, 5.0);
    assert_eq!(slow.take(), Some(1..2));
    assert_eq!(slow.take(), Some(2..3));
    assert_eq!(slow.take(), None);
    // A chunk timed at zero (or a clock that failed) does not stall the schedule.
    let mut instant = Claims::new(10, 1);
    instant.take();
    instant.done(1, 0.0);
    // Half of what is left: the one-thread share.
    assert_eq!(instant.take(), Some(1..6));
    // Groups: by work or by rows, whichever comes first.
    assert!(!group_full(10, GROUP_SECONDS * 0.99));
    assert!(group_full(10, GROUP_SECONDS));
    assert!(group_full(GROUP_MAX_ROWS, 0.0));
    assert!(!group_full(GROUP_MAX_ROWS - 1, 0.0));
}

/// A thread decodes the tasks of its chunks into one `TaskParams` (`Plan::task_into`) and
/// their stances into one `ModelStanceSpec` (`Plan::stance_spec_into`): each comes out as
/// decoded afresh (`Plan::task`, `Plan::stance_spec`), whatever the task before it, on every
/// example job (grid axes, points, design overrides, adaptive samples, three-leg stances).
#[test]
fn tasks_decoded_into_reused_buffers_equal_fresh_ones() {
    let mut checked = 0;
    for entry in std::fs::read_dir(repo().join("jobs")).unwrap() {
        let path = entry.unwrap().path();
        if path.extension().is_none_or(|e| e != "toml") {
            continue;
        }
        let plan = legfeas::app::plan_job(&path).unwrap();
        if !matches!(plan.work, legfeas::job::plan::Work::Regions(_)) {
            continue;
        }
        let mut reused = legfeas::job::plan::TaskParams::default();
        let mut spec = plan.stance_spec(&plan.task(0));
        // Forward, then backward: the buffers hold another task's values each time.
        let n = plan.n_tasks.min(400);
        for t in (0..n).chain((0..n).rev()) {
            plan.task_into(t, &mut reused);
            // (As text: the values not set are NaN, which no `==` holds equal.)
            assert_eq!(
                format!("{reused:?}"),
                format!("{:?}", plan.task(t)),
                "{}: task {t}",
                path.display()
            );
            plan.stance_spec_into(&reused, &mut spec);
            assert_eq!(
                format!("{spec:?}"),
                format!("{:?}", plan.stance_spec(&plan.task(t))),
                "{}: the stance of task {t}",
                path.display()
            );
            checked += 1;
        }
    }
    assert!(checked > 1000, "{checked} tasks checked");
}
