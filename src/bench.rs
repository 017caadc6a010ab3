//! Layer 10 (bench) — may use: everything below, rayon.
//!
//! `legfeas bench`: the standard workloads of the criterion benches, runnable from the
//! installed binary. Each workload is one unit of work ("item": a region, a global region, an
//! FWP, a limit-cycle sweep, a whole small job) on the problems shipped in `jobs/` (compiled
//! in). For 1 and 2 threads, batches of independent items run on a rayon pool of that size;
//! a batch is sized (on one thread) to take about [`BenchConfig::batch_seconds`], and
//! [`BenchConfig::rounds`] batches are timed. Reported per workload and thread count: the
//! median, min and max time per item (batch time / batch size — on 2 threads the wall time
//! per item, so it halves when the work scales), items per second, the CPU time per item
//! summed over the threads (the same on 1 and 2 threads when the threads do not slow each
//! other down), the hypervisor's steal time over the batches' wall time × threads (what a
//! virtual machine takes from the threads), the threads' voluntary context switches per
//! batch (they waited), and the scaling (throughput on 2 threads over 1 thread), by wall time
//! and by CPU time. Each thread owns its workspace and takes the next block of items from a
//! shared counter; the thread counts run in interleaved rounds with the same batch, and the
//! scaling is the median of the rounds' paired ratios, so that a drift of the machine's
//! speed falls on both alike. Where the threads neither wait nor take longer per item, the
//! scaling by CPU time is the thread count, and what the wall-clock scaling lacks is the
//! steal time.

use crate::eval::{parse, solve, Problem, Workspace};
use crate::exec::{self, ExecError, MemorySink, NoProgress};
use crate::job::{resolve, Plan};
use serde_json::{json, Value};
use std::sync::atomic::{AtomicUsize, Ordering};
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
            rounds: 15,
            batch_seconds: 0.1,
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
    /// Median CPU time per item summed over the threads: equal on 1 and 2 threads when the
    /// threads do not slow each other down (`None` without a per-thread clock).
    pub cpu_us_per_item: Option<f64>,
    /// The hypervisor's steal time over the batches' wall time × threads (Linux: the `steal`
    /// time of `/proc/stat`, all the machine's CPUs'; `None` elsewhere): what a virtual
    /// machine takes from the threads without their knowing.
    pub steal: Option<f64>,
    /// The threads' voluntary context switches (they waited: a lock, the allocator, I/O)
    /// per batch, median over the rounds (Linux; `None` elsewhere).
    pub waits_per_batch: Option<f64>,
}

#[derive(Clone, Debug, PartialEq)]
pub struct WorkloadResult {
    pub name: &'static str,
    pub what: &'static str,
    pub figures: Vec<Figure>,
    /// Throughput on the largest thread count over one thread: the median over rounds of the
    /// paired ratio of batch times.
    pub scaling: f64,
    /// The same by CPU time: the largest thread count over one times the ratio of their CPU
    /// times per item (the median over rounds of the paired ratio), the scaling the threads
    /// give where the machine runs them all the time (`None` without a per-thread clock).
    pub cpu_scaling: Option<f64>,
}

enum Work {
    Problem(Box<Problem>),
    Job(Box<Plan>),
    /// The machine's own scaling: [`reference_item`], arithmetic in L1 with no allocation
    /// and nothing shared.
    Reference,
}

/// Size of the reference kernel's matrix.
const REF_N: usize = 24;

/// One item of the reference workload: 16 Gaussian eliminations with partial pivoting of a
/// fixed, well-conditioned 24 × 24 matrix held on the stack (~20 µs; FP arithmetic, loads,
/// stores and branches like the simplex's pivots, with no allocation and no shared data).
/// Returns the sum of the pivots' logarithms (so the work cannot be optimised away).
fn reference_item() -> f64 {
    let mut acc = 0.0;
    for rep in 0..16 {
        let mut a = [[0.0f64; REF_N]; REF_N];
        for (i, row) in a.iter_mut().enumerate() {
            for (j, x) in row.iter_mut().enumerate() {
                *x = ((i * 7 + j * 13 + rep) % 17) as f64 / 17.0 + if i == j { 4.0 } else { 0.0 };
            }
        }
        for k in 0..REF_N {
            let p = (k..REF_N)
                .max_by(|&x, &y| a[x][k].abs().total_cmp(&a[y][k].abs()))
                .unwrap_or(k);
            a.swap(k, p);
            let pivot = a[k][k];
            acc += pivot.abs().ln();
            let (top, rest) = a.split_at_mut(k + 1);
            let rk = &top[k];
            for row in rest.iter_mut() {
                let f = row[k] / pivot;
                for j in k..REF_N {
                    row[j] -= f * rk[j];
                }
            }
        }
    }
    acc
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
    let mut w = vec![Workload {
        name: "reference_kernel",
        what: "the machine's own scaling: Gaussian eliminations in L1, nothing allocated or shared",
        work: Work::Reference,
    }];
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
        what: "HyQ global region by adaptive SIP, 32 directions to start with, to area_rel 0.005 (jobs/hyq_global_sip.json)",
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

/// Runs `n` items on `pool`, each thread taking the next block of items from a shared counter
/// with its own workspace (one per thread, built once per batch). A block is 1/64 of a
/// thread's share (at least one item), so that the counter's cache line does not pass between
/// the cores once per sub-microsecond item. Returns the batch's wall time, its threads' CPU
/// time and waits, and the machine's steal time meanwhile ([`Batch`]).
fn run_batch(w: &Workload, n: usize, pool: &rayon::ThreadPool) -> Batch {
    let next = AtomicUsize::new(0);
    let block = (n / (64 * pool.current_num_threads())).max(1);
    // Items until the counter runs out, a block at a time.
    let items = |item: &mut dyn FnMut()| loop {
        let start = next.fetch_add(block, Ordering::Relaxed);
        if start >= n {
            break;
        }
        for _ in start..(start + block).min(n) {
            item();
        }
    };
    let steal0 = steal_seconds();
    let t0 = Instant::now();
    let per_thread: Vec<(Option<f64>, Option<u64>)> = pool.broadcast(|_| {
        let (c0, w0) = (thread_cpu_seconds(), thread_waits());
        match &w.work {
            Work::Problem(p) => {
                let mut ws = Workspace::default();
                items(&mut || {
                    std::hint::black_box(solve(p, &mut ws));
                });
            }
            Work::Reference => items(&mut || {
                std::hint::black_box(reference_item());
            }),
            Work::Job(plan) => {
                // One job per item, on one thread each: the items are the parallel unit.
                let chunks: Vec<u64> = (0..plan.n_chunks()).collect();
                items(&mut || {
                    let sink = MemorySink(Default::default());
                    exec::run_on_current_thread(plan, &chunks, &sink, &NoProgress)
                        .expect("the example job runs");
                });
            }
        }
        let cpu = c0.and_then(|c0| Some(thread_cpu_seconds()? - c0));
        let waits = w0.and_then(|w0| Some(thread_waits()?.saturating_sub(w0)));
        (cpu, waits)
    });
    let wall = t0.elapsed().as_secs_f64();
    let steal = steal0.and_then(|s0| Some((steal_seconds()? - s0).max(0.0)));
    Batch {
        wall,
        cpu: per_thread.iter().map(|t| t.0).sum(),
        waits: per_thread.iter().map(|t| t.1).sum(),
        steal,
    }
}

/// One batch's figures: its wall time, the threads' CPU time and voluntary context switches,
/// and the machine's steal time meanwhile (seconds; `None` where not measured).
struct Batch {
    wall: f64,
    cpu: Option<f64>,
    waits: Option<u64>,
    steal: Option<f64>,
}

/// The machine's steal time so far, summed over its CPUs (Linux: `/proc/stat`), in seconds.
fn steal_seconds() -> Option<f64> {
    #[cfg(target_os = "linux")]
    {
        let stat = std::fs::read_to_string("/proc/stat").ok()?;
        let cpu = stat.lines().next()?.strip_prefix("cpu ")?;
        // user nice system idle iowait irq softirq steal …, in clock ticks.
        let ticks: f64 = cpu.split_whitespace().nth(7)?.parse().ok()?;
        // SAFETY: sysconf only reads a configuration value.
        let hz = unsafe { libc::sysconf(libc::_SC_CLK_TCK) };
        (hz > 0).then(|| ticks / hz as f64)
    }
    #[cfg(not(target_os = "linux"))]
    {
        None
    }
}

/// This thread's voluntary context switches so far (Linux).
fn thread_waits() -> Option<u64> {
    #[cfg(target_os = "linux")]
    {
        // SAFETY: an all-zero rusage is a valid value; the call only writes into it.
        let mut u: libc::rusage = unsafe { std::mem::zeroed() };
        // SAFETY: `u` is a valid, writable rusage.
        let rc = unsafe { libc::getrusage(libc::RUSAGE_THREAD, &mut u) };
        (rc == 0).then_some(u.ru_nvcsw as u64)
    }
    #[cfg(not(target_os = "linux"))]
    {
        None
    }
}

/// This thread's CPU time (user + system), in seconds.
fn thread_cpu_seconds() -> Option<f64> {
    #[cfg(unix)]
    {
        let mut t = libc::timespec {
            tv_sec: 0,
            tv_nsec: 0,
        };
        // SAFETY: `t` is a valid, writable timespec; the call only writes into it.
        let rc = unsafe { libc::clock_gettime(libc::CLOCK_THREAD_CPUTIME_ID, &mut t) };
        (rc == 0).then_some(t.tv_sec as f64 + t.tv_nsec as f64 * 1e-9)
    }
    #[cfg(not(unix))]
    {
        None
    }
}

fn lcm(a: usize, b: usize) -> usize {
    let gcd = |mut a: usize, mut b: usize| {
        while b != 0 {
            (a, b) = (b, a % b);
        }
        a
    };
    a / gcd(a, b) * b
}

fn median(v: &mut [f64]) -> f64 {
    v.sort_by(f64::total_cmp);
    v[v.len() / 2]
}

/// Measures every workload; `filter` keeps the workloads whose name contains it.
///
/// The thread counts are measured in interleaved rounds (1, 2, then 2, 1, …) with the same
/// batch, so that a drift of the machine's speed during the run falls on both alike; the
/// scaling is the median over rounds of the paired ratio of the two batch times.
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
    let pools = cfg
        .threads
        .iter()
        .map(|&t| pool_of(t))
        .collect::<Result<Vec<_>, _>>()?;
    let mut out = Vec::new();
    for w in workloads()
        .into_iter()
        .filter(|w| filter.is_none_or(|f| w.name.contains(f)))
    {
        // Calibrate the batch on one thread (one warm-up item first), on batches doubled
        // until they take a tenth of the target: a batch of one sub-microsecond item would
        // time the pool's start, not the item, and make the batches far too small.
        run_batch(&w, 1, &pools[0]);
        let mut probe = 1;
        let t = loop {
            let t = run_batch(&w, probe, &pools[0]).wall;
            if t >= 0.1 * cfg.batch_seconds || probe >= 1 << 20 {
                break t / probe as f64;
            }
            probe *= 2;
        };
        // A whole number of items per thread: with items of ~10 ms in a batch of 0.1 s, an odd
        // batch leaves one thread an item more than the other, and the scaling measured
        // would be the batch's remainder (9 items: 9 / 5 = 1.8× at best), not the threads'.
        let whole = cfg.threads.iter().fold(1, |l, &k| lcm(l, k.max(1)));
        let batch = ((cfg.batch_seconds / t.max(1e-9)).ceil() as usize)
            .clamp(2, 1_000_000)
            .next_multiple_of(whole);
        for pool in &pools[1..] {
            run_batch(&w, pool.current_num_threads(), pool); // wake the pool's threads
        }
        // wall[k][r], cpu[k][r]: thread count k, round r, per item; waits[k][r] per batch;
        // steal[k]: the steal time and the CPU time (wall × threads) over the rounds.
        let mut wall = vec![Vec::new(); pools.len()];
        let mut cpu = vec![Vec::new(); pools.len()];
        let mut waits = vec![Vec::new(); pools.len()];
        let mut steal = vec![Some((0.0, 0.0)); pools.len()];
        for r in 0..cfg.rounds {
            for i in 0..pools.len() {
                let k = if r % 2 == 0 { i } else { pools.len() - 1 - i };
                let b = run_batch(&w, batch, &pools[k]);
                wall[k].push(b.wall * 1e6 / batch as f64);
                cpu[k].push(b.cpu.map(|c| c * 1e6 / batch as f64));
                waits[k].push(b.waits.map(|w| w as f64));
                let threads = pools[k].current_num_threads() as f64;
                steal[k] = steal[k]
                    .zip(b.steal)
                    .map(|((s, t), x)| (s + x, t + b.wall * threads));
            }
        }
        let last = pools.len() - 1;
        let mut ratios: Vec<f64> = (0..cfg.rounds)
            .map(|r| wall[0][r] / wall[last][r])
            .collect();
        let scaling = median(&mut ratios);
        let figures: Vec<Figure> = (0..pools.len())
            .map(|k| {
                let v = &mut wall[k];
                let min = v.iter().copied().fold(f64::INFINITY, f64::min);
                let max = v.iter().copied().fold(0.0, f64::max);
                let med = median(v);
                let cpu_us = cpu[k].iter().copied().collect::<Option<Vec<f64>>>();
                Figure {
                    threads: cfg.threads[k],
                    batch,
                    median_us: med,
                    min_us: min,
                    max_us: max,
                    items_per_second: 1e6 / med,
                    cpu_us_per_item: cpu_us.map(|mut c| median(&mut c)),
                    steal: steal[k].map(|(s, t)| s / t.max(1e-9)),
                    waits_per_batch: waits[k]
                        .iter()
                        .copied()
                        .collect::<Option<Vec<f64>>>()
                        .map(|mut v| median(&mut v)),
                }
            })
            .collect();
        // (The rounds' CPU times are in round order: the medians above sorted copies.)
        let threads = figures[last].threads as f64 / figures[0].threads.max(1) as f64;
        let cpu_scaling = (0..cfg.rounds)
            .map(|r| Some(threads * cpu[0][r]? / cpu[last][r]?.max(1e-12)))
            .collect::<Option<Vec<f64>>>()
            .map(|mut v| median(&mut v));
        out.push(WorkloadResult {
            name: w.name,
            what: w.what,
            figures,
            scaling,
            cpu_scaling,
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
        "| workload | threads | median / item | min | max | items/s | CPU / item | steal | waits / batch | scaling | by CPU |\n|---|---|---|---|---|---|---|---|---|---|---|\n",
    );
    for r in results {
        for (i, f) in r.figures.iter().enumerate() {
            let last = i + 1 == r.figures.len() && i > 0;
            s.push_str(&format!(
                "| {} | {} | {} | {} | {} | {:.1} | {} | {} | {} | {} | {} |\n",
                if i == 0 { r.name } else { "" },
                f.threads,
                fmt_us(f.median_us),
                fmt_us(f.min_us),
                fmt_us(f.max_us),
                f.items_per_second,
                f.cpu_us_per_item.map_or("".into(), fmt_us),
                f.steal.map_or("".into(), |s| format!("{:.0} %", 100.0 * s)),
                f.waits_per_batch.map_or("".into(), |w| format!("{w:.0}")),
                if last {
                    format!("{:.2}×", r.scaling)
                } else {
                    String::new()
                },
                match (last, r.cpu_scaling) {
                    (true, Some(c)) => format!("{c:.2}×"),
                    _ => String::new(),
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
            "cpu_scaling": r.cpu_scaling,
            "figures": r.figures.iter().map(|f| json!({
                "threads": f.threads, "batch": f.batch, "median_us": f.median_us,
                "min_us": f.min_us, "max_us": f.max_us, "items_per_second": f.items_per_second,
                "cpu_us_per_item": f.cpu_us_per_item, "steal": f.steal,
                "waits_per_batch": f.waits_per_batch,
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
