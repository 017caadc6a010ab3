//! Layer 10 (bench) — may use: everything below, rayon.
//!
//! `legfeas bench`: the standard workloads of the criterion benches, runnable from the
//! installed binary. Each workload is one unit of work ("item": a region, a global region, an
//! FWP, a limit-cycle sweep, a whole small job) on the problems shipped in `jobs/` (compiled
//! in). For 1 and 2 threads, batches of independent items run on a rayon pool of that size;
//! a batch is sized (on one thread) to take about [`BenchConfig::batch_seconds`], and
//! [`BenchConfig::rounds`] batches are timed. Reported per workload and thread count: the
//! median, min and max time per item (batch time / batch size — on 2 threads the wall time
//! per item, so it halves when the work scales), items per second, and the scaling
//! (throughput on 2 threads over 1 thread).

use crate::eval::{parse, solve, Problem, Workspace};
use crate::exec::{self, ExecError, MemorySink, NoProgress};
use crate::job::{resolve, Plan};
use rayon::prelude::*;
use serde_json::{json, Value};
use std::time::Instant;

/// How long to measure.
#[derive(Clone, Copy, Debug)]
pub struct BenchConfig {
    pub rounds: usize,
    pub batch_seconds: f64,
    pub threads: [usize; 2],
}

impl Default for BenchConfig {
    fn default() -> Self {
        BenchConfig {
            rounds: 7,
            batch_seconds: 0.3,
            threads: [1, 2],
        }
    }
}

impl BenchConfig {
    /// A fast, noisy configuration (tests, smoke runs).
    pub fn quick() -> Self {
        BenchConfig {
            rounds: 3,
            batch_seconds: 0.02,
            threads: [1, 2],
        }
    }
}

/// One workload's figures at one thread count.
#[derive(Clone, Debug, PartialEq)]
pub struct Figure {
    pub threads: usize,
    pub batch: usize,
    pub median_us: f64,
    pub min_us: f64,
    pub max_us: f64,
    pub items_per_second: f64,
}

#[derive(Clone, Debug, PartialEq)]
pub struct WorkloadResult {
    pub name: &'static str,
    pub what: &'static str,
    pub figures: Vec<Figure>,
    /// Throughput on the largest thread count over one thread.
    pub scaling: f64,
}

enum Work {
    Problem(Box<Problem>),
    Job(Box<Plan>),
}

struct Workload {
    name: &'static str,
    what: &'static str,
    work: Work,
}

fn problem(text: &str) -> Box<Problem> {
    Box::new(parse(text).expect("a shipped benchmark problem"))
}

/// The region problem of `jobs/hyq_feasible.json` as `kind`, with `legs` contacts.
fn hyq_region(kind: &str, legs: usize) -> Box<Problem> {
    let mut v: Value = serde_json::from_str(include_str!("../jobs/hyq_feasible.json")).unwrap();
    v["kind"] = json!(kind);
    let c = v["contacts"].as_array_mut().unwrap();
    c.truncate(legs);
    problem(&v.to_string())
}

fn workloads() -> Vec<Workload> {
    let mut w = Vec::new();
    for (kind, legs, name) in [
        ("friction", 4, "friction_4_legs"),
        ("actuation", 4, "actuation_4_legs"),
        ("feasible", 4, "feasible_4_legs"),
        ("friction", 3, "friction_3_legs"),
        ("actuation", 3, "actuation_3_legs"),
        ("feasible", 3, "feasible_3_legs"),
    ] {
        w.push(Workload {
            name,
            what: "HyQ local region, raw Jacobians (jobs/hyq_feasible.json)",
            work: Work::Problem(hyq_region(kind, legs)),
        });
    }
    w.push(Workload {
        name: "model_feasible_ik",
        what: "HyQ model-based feasible region, 4 IKs (jobs/hyq_model_feasible.json)",
        work: Work::Problem(problem(include_str!("../jobs/hyq_model_feasible.json"))),
    });
    w.push(Workload {
        name: "global_sip_32",
        what: "HyQ global region by SIP, 32 directions (jobs/hyq_global_sip.json)",
        work: Work::Problem(problem(include_str!("../jobs/hyq_global_sip.json"))),
    });
    w.push(Workload {
        name: "global_voronoi_200",
        what: "HyQ global region by Voronoi, 200 samples (jobs/hyq_global_voronoi.json)",
        work: Work::Problem(problem(include_str!("../jobs/hyq_global_voronoi.json"))),
    });
    w.push(Workload {
        name: "fwp_3_contacts",
        what: "HyQ FWP, AWP and CWC of 3 contacts, 4 factors (jobs/hyq_fwp.json)",
        work: Work::Problem(problem(include_str!("../jobs/hyq_fwp.json"))),
    });
    w.push(Workload {
        name: "limit_cycle_sweep",
        what: "bounding limit cycles, 6 stance times (jobs/limit_cycle_sweep.json)",
        work: Work::Problem(problem(include_str!("../jobs/limit_cycle_sweep.json"))),
    });
    let plan = resolve(
        include_str!("../jobs/hyq_payload_knee.toml"),
        "jobs/hyq_payload_knee.toml",
        "hyq_payload_knee",
        &crate::eval::ShippedModels,
    )
    .expect("the shipped example job");
    w.push(Workload {
        name: "job_hyq_payload_knee",
        what: "the example job end to end into memory, 60 tasks × 2 regions",
        work: Work::Job(Box::new(plan)),
    });
    w
}

/// Runs `n` items on the current rayon pool.
fn run_items(w: &Workload, n: usize) {
    match &w.work {
        Work::Problem(p) => (0..n)
            .into_par_iter()
            .for_each_init(Workspace::default, |ws, _| {
                std::hint::black_box(solve(p, ws));
            }),
        Work::Job(plan) => (0..n).into_par_iter().for_each(|_| {
            // One job per item, on one thread each: the items are the parallel unit.
            let chunks: Vec<u64> = (0..plan.n_chunks()).collect();
            let sink = MemorySink(Default::default());
            exec::run(plan, &chunks, 1, &sink, &NoProgress).expect("the example job runs");
        }),
    }
}

fn median(v: &mut [f64]) -> f64 {
    v.sort_by(f64::total_cmp);
    v[v.len() / 2]
}

/// Measures every workload; `filter` keeps the workloads whose name contains it.
pub fn run(cfg: &BenchConfig, filter: Option<&str>) -> Result<Vec<WorkloadResult>, ExecError> {
    let pool_of = |threads: usize| {
        rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .map_err(|e| ExecError::Threads {
                threads,
                message: e.to_string(),
            })
    };
    let mut out = Vec::new();
    for w in workloads()
        .into_iter()
        .filter(|w| filter.is_none_or(|f| w.name.contains(f)))
    {
        // Calibrate the batch on one thread (one warm-up item first).
        let one = pool_of(1)?;
        let t = one.install(|| {
            run_items(&w, 1);
            let t0 = Instant::now();
            run_items(&w, 1);
            t0.elapsed().as_secs_f64()
        });
        let batch = ((cfg.batch_seconds / t.max(1e-9)).ceil() as usize).clamp(2, 1_000_000);
        let mut figures = Vec::new();
        for &threads in &cfg.threads {
            let pool = pool_of(threads)?;
            let mut per_item: Vec<f64> = (0..cfg.rounds)
                .map(|_| {
                    pool.install(|| {
                        let t0 = Instant::now();
                        run_items(&w, batch);
                        t0.elapsed().as_secs_f64() * 1e6 / batch as f64
                    })
                })
                .collect();
            let min = per_item.iter().copied().fold(f64::INFINITY, f64::min);
            let max = per_item.iter().copied().fold(0.0, f64::max);
            let med = median(&mut per_item);
            figures.push(Figure {
                threads,
                batch,
                median_us: med,
                min_us: min,
                max_us: max,
                items_per_second: 1e6 / med,
            });
        }
        let scaling = figures.last().unwrap().items_per_second / figures[0].items_per_second;
        out.push(WorkloadResult {
            name: w.name,
            what: w.what,
            figures,
            scaling,
        });
    }
    Ok(out)
}

fn fmt_us(us: f64) -> String {
    if us >= 1e6 {
        format!("{:.2} s", us / 1e6)
    } else if us >= 1e3 {
        format!("{:.2} ms", us / 1e3)
    } else {
        format!("{us:.1} µs")
    }
}

/// The results as a Markdown table.
pub fn table(results: &[WorkloadResult]) -> String {
    let mut s = String::from(
        "| workload | threads | median / item | min | max | items/s | scaling |\n|---|---|---|---|---|---|---|\n",
    );
    for r in results {
        for (i, f) in r.figures.iter().enumerate() {
            s.push_str(&format!(
                "| {} | {} | {} | {} | {} | {:.1} | {} |\n",
                if i == 0 { r.name } else { "" },
                f.threads,
                fmt_us(f.median_us),
                fmt_us(f.min_us),
                fmt_us(f.max_us),
                f.items_per_second,
                if i + 1 == r.figures.len() && i > 0 {
                    format!("{:.2}×", r.scaling)
                } else {
                    String::new()
                },
            ));
        }
    }
    s
}

/// The results as JSON, with the machine, version and commit.
pub fn to_json(results: &[WorkloadResult], cfg: &BenchConfig, machine: Value) -> Value {
    json!({
        "legfeas_version": env!("CARGO_PKG_VERSION"),
        "commit": option_env!("LEGFEAS_GIT_COMMIT").unwrap_or("unknown"),
        "machine": machine,
        "config": {"rounds": cfg.rounds, "batch_seconds": cfg.batch_seconds, "threads": cfg.threads},
        "workloads": results.iter().map(|r| json!({
            "name": r.name,
            "what": r.what,
            "scaling": r.scaling,
            "figures": r.figures.iter().map(|f| json!({
                "threads": f.threads, "batch": f.batch, "median_us": f.median_us,
                "min_us": f.min_us, "max_us": f.max_us, "items_per_second": f.items_per_second,
            })).collect::<Vec<_>>(),
        })).collect::<Vec<_>>(),
    })
}

/// What this machine is: CPU model (Linux `/proc/cpuinfo`), logical cores, OS, architecture.
pub fn machine() -> Value {
    let cpu = std::fs::read_to_string("/proc/cpuinfo")
        .ok()
        .and_then(|t| {
            t.lines()
                .find(|l| l.starts_with("model name"))
                .and_then(|l| l.split(':').nth(1))
                .map(|s| s.trim().to_string())
        })
        .unwrap_or_else(|| "unknown".into());
    json!({
        "cpu": cpu,
        "logical_cores": std::thread::available_parallelism().map(|n| n.get()).unwrap_or(1),
        "os": std::env::consts::OS,
        "arch": std::env::consts::ARCH,
    })
}
