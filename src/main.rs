//! The `legfeas` binary: argument parsing, file reading, timing, progress, printing and exit
//! codes over the library ([`legfeas::eval`], [`legfeas::app`]).
//!
//! Exit codes: 0 — an answer or a completed run (empty or unbounded regions are answers);
//! 1 — a run completed but too many rows ended in solver failures; 2 — bad input or a fatal
//! error (nothing computed is lost: finished chunks stay, and the run resumes).

/// `println!` to stdout through [`out`] (a closed pipe ends the process quietly).
macro_rules! say {
    ($($t:tt)*) => { out(&format!("{}\n", format_args!($($t)*))) };
}
/// `print!` through [`out`].
macro_rules! say_raw {
    ($($t:tt)*) => { out(&format!($($t)*)) };
}
/// `eprintln!` that never panics: a closed stderr loses the message, not the run.
macro_rules! tell {
    ($($t:tt)*) => {{ let _ = writeln!(std::io::stderr(), $($t)*); }};
}
/// `eprint!` that never panics.
macro_rules! tell_raw {
    ($($t:tt)*) => {{ let _ = write!(std::io::stderr(), $($t)*); }};
}

use clap::{Parser, Subcommand};
use legfeas::app::{plan_job, run_plan, Error, RunOptions};
use legfeas::exec::{Counts, Progress};
use std::io::{IsTerminal, Write};
use std::process::ExitCode;
use std::sync::Mutex;
use std::time::Instant;

#[derive(Parser)]
#[command(
    name = "legfeas",
    version,
    about = "Feasible CoM regions of legged robots"
)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    /// Solve one problem (SPEC §4) and print the result as JSON.
    Eval {
        /// The problem file (JSON).
        problem: std::path::PathBuf,
        /// Also time the computation alone over N runs (no process start, no I/O) and add
        /// "timing": {"runs", "median_us", "min_us"} to the result.
        #[arg(long, value_name = "N")]
        repeat: Option<usize>,
    },
    /// Print what a job would run, without computing.
    Plan {
        /// The job file (TOML).
        job: std::path::PathBuf,
    },
    /// Run a job (or resume it), writing its Parquet dataset.
    Run {
        /// The job file (TOML).
        job: std::path::PathBuf,
        /// Threads, for the rows and for planning CVT and adaptive samples (default: all cores).
        #[arg(long, default_value_t = 0)]
        threads: usize,
        /// Output directory (default: the job's `output`).
        #[arg(long)]
        output: Option<std::path::PathBuf>,
        /// This run's shard (default: from SLURM_ARRAY_TASK_ID, JOB_COMPLETION_INDEX,
        /// AWS_BATCH_JOB_ARRAY_INDEX or HQ_TASK_ID when --shard-count is given, else 0).
        #[arg(long)]
        shard_index: Option<u64>,
        /// Number of shards the job is split into.
        #[arg(long, default_value_t = 1)]
        shard_count: u64,
        /// Replace the results of a different job in the output directory.
        #[arg(long)]
        restart: bool,
        /// No progress and no summary.
        #[arg(long)]
        quiet: bool,
    },
    /// Draw a figure as SVG, or PNG when OUT ends in .png.
    Plot {
        #[command(subcommand)]
        figure: Figure,
        /// The figure file (.svg or .png); an existing file is replaced only with --force.
        #[arg(long, short, global = true)]
        out: Option<std::path::PathBuf>,
        /// Replace an existing figure file.
        #[arg(long, global = true)]
        force: bool,
    },
    /// Import a robot description, or summarise a model.
    Model {
        #[command(subcommand)]
        command: ModelCommand,
    },
    /// Time the standard workloads (regions, model-based region, SIP, Voronoi, FWP, limit
    /// cycles, a small job) on 1 and 2 threads; print a table and write it as JSON.
    Bench {
        /// Only the workloads whose name contains this.
        #[arg(long)]
        filter: Option<String>,
        /// Short batches and few rounds (a smoke test; noisy figures).
        #[arg(long)]
        quick: bool,
        /// Where to write the JSON (default: legfeas-bench-<unix time>.json); an existing
        /// file is never overwritten.
        #[arg(long)]
        json: Option<std::path::PathBuf>,
    },
}

#[derive(Subcommand)]
enum ModelCommand {
    /// Import a robot description into a model folder (the description copied, and a
    /// model.toml with every decision and assumption noted), then check it with `show`.
    Import {
        /// The URDF or MJCF file.
        description: std::path::PathBuf,
        /// Its SRDF (limbs from the end effectors, the default pose from a group state);
        /// without it, limbs are detected from the tree.
        #[arg(long)]
        srdf: Option<std::path::PathBuf>,
        /// The model name (default: the URDF's robot name).
        #[arg(long)]
        name: Option<String>,
        /// The folder the model folder is written in; an existing model folder is never
        /// replaced.
        #[arg(long, default_value = ".")]
        out: std::path::PathBuf,
    },
    /// Summarise a model (shipped name, model folder or model.toml): limbs, joints with
    /// limits and classes, mass, CoM, the default pose's feet and the standing region.
    Show { model: String },
}

#[derive(Subcommand)]
enum Figure {
    /// The friction, actuation and feasible regions of a region problem overlaid (with the
    /// global feasible region by SIP on a model), the projected feet, the CoM and its margin.
    Regions {
        /// A region problem file (JSON, as `legfeas eval` takes): kind "friction",
        /// "actuation" or "feasible", raw contacts or a model, e.g. jobs/hyq_model_feasible.json.
        problem: std::path::PathBuf,
    },
    /// A volume problem: its slices per trunk height and their areas.
    Volume {
        /// A volume problem file (JSON, kind "volume"), e.g. jobs/hyq_volume.json.
        problem: std::path::PathBuf,
    },
    /// A limit_cycle problem: max |λ| against stance time.
    Cycles {
        /// A limit_cycle problem file (JSON, kind "limit_cycle"), e.g.
        /// jobs/limit_cycle_sweep.json.
        problem: std::path::PathBuf,
    },
    /// The regions of the dataset rows that match every --where (e.g. task_id=5), overlaid
    /// with the CoM and its margin.
    Rows {
        /// The dataset directory (the job's output).
        dataset: std::path::PathBuf,
        /// Keep only rows with COLUMN=VALUE (repeatable).
        #[arg(long = "where", value_name = "COLUMN=VALUE", required = true)]
        filters: Vec<String>,
    },
    /// A design-study chart from a dataset: Y against X, one line per value of LINES.
    Study {
        /// The dataset directory (the job's output).
        dataset: std::path::PathBuf,
        /// The rows' analysis (`feasible`, `global_feasible`, `wrench_polytope`, …).
        #[arg(long, default_value = "feasible")]
        analysis: String,
        /// The sweep axis column, e.g. payload_kg.
        #[arg(long)]
        x: String,
        /// The result column, e.g. area_m2 or margin_m.
        #[arg(long)]
        y: String,
        /// One line per value of this column, e.g. torque_scale_kfe.
        #[arg(long)]
        lines: Option<String>,
        /// Keep only rows with COLUMN=VALUE (repeatable), e.g. stance_legs=lf,rf,lh,rh.
        #[arg(long = "where", value_name = "COLUMN=VALUE")]
        filters: Vec<String>,
        /// Draw even when several rows fall on one X of one line (they differ in a column
        /// that is neither X nor LINES); without it such a chart is refused.
        #[arg(long)]
        allow_mixed: bool,
    },
    /// The samples of a sampled dataset (`[samples]`) projected on two columns, coloured by
    /// the answer (feasible, infeasible, or the status).
    Samples {
        /// The dataset directory (the job's output).
        dataset: std::path::PathBuf,
        /// The rows' analysis.
        #[arg(long, default_value = "feasible")]
        analysis: String,
        /// The horizontal column, e.g. terrain_pitch_rad.
        #[arg(long)]
        x: String,
        /// The vertical column, e.g. trunk_z_m.
        #[arg(long)]
        y: String,
        /// Keep only rows with COLUMN=VALUE (repeatable), e.g. payload_kg=0.
        #[arg(long = "where", value_name = "COLUMN=VALUE")]
        filters: Vec<String>,
    },
}

/// `COLUMN=VALUE` arguments.
fn pairs(filters: &[String]) -> Result<Vec<(String, String)>, Error> {
    filters
        .iter()
        .map(|f| {
            f.split_once('=')
                .map(|(k, v)| (k.to_string(), v.to_string()))
                .ok_or_else(|| Error::Usage(format!("--where {f}: write COLUMN=VALUE")))
        })
        .collect()
}

fn plot(
    figure: Figure,
    out: Option<std::path::PathBuf>,
    force: bool,
) -> Result<std::path::PathBuf, Error> {
    use legfeas::app::figures;
    use legfeas::plot;
    let Some(out) = out else {
        return Err(Error::Usage(
            "give the figure file with --out FIG.svg (or .png)".into(),
        ));
    };
    let png = match out.extension().and_then(|e| e.to_str()) {
        Some("svg") => false,
        Some("png") => true,
        _ => {
            return Err(Error::Usage(format!(
                "--out {}: the figure file must end in .svg or .png",
                out.display()
            )))
        }
    };
    if out.exists() && !force {
        return Err(Error::Usage(format!(
            "--out {}: the file exists; give another path or --force",
            out.display()
        )));
    }
    let svg = match figure {
        Figure::Regions { problem } => plot::region_svg(&figures::regions(&problem)?)?,
        Figure::Volume { problem } => plot::slices_svg(&figures::volume(&problem)?)?,
        Figure::Cycles { problem } => plot::line_svg(&figures::cycles(&problem)?)?,
        Figure::Rows { dataset, filters } => {
            plot::region_svg(&figures::rows(&dataset, &pairs(&filters)?)?)?
        }
        Figure::Study {
            dataset,
            analysis,
            x,
            y,
            lines,
            filters,
            allow_mixed,
        } => {
            let (chart, warnings) = figures::study(
                &dataset,
                &analysis,
                &x,
                &y,
                lines.as_deref(),
                &pairs(&filters)?,
                allow_mixed,
            )?;
            for w in warnings {
                tell!("legfeas: warning: {w}");
            }
            plot::line_svg(&chart)?
        }
        Figure::Samples {
            dataset,
            analysis,
            x,
            y,
            filters,
        } => plot::line_svg(&figures::samples(
            &dataset,
            &analysis,
            &x,
            &y,
            &pairs(&filters)?,
        )?)?,
    };
    let bytes = if png {
        plot::png(&svg)?
    } else {
        svg.into_bytes()
    };
    std::fs::write(&out, bytes)
        .map_err(|e| Error::Usage(format!("--out {}: {e}", out.display())))?;
    Ok(out)
}

fn bench(
    filter: Option<&str>,
    quick: bool,
    json: Option<std::path::PathBuf>,
) -> Result<std::path::PathBuf, Error> {
    let path = json.unwrap_or_else(|| {
        let t = std::time::SystemTime::now()
            .duration_since(std::time::UNIX_EPOCH)
            .map(|d| d.as_secs())
            .unwrap_or(0);
        std::path::PathBuf::from(format!("legfeas-bench-{t}.json"))
    });
    // Refuse before measuring, not after.
    if path.exists() {
        return Err(Error::Usage(format!(
            "--json {}: the file exists; give another path (results are never overwritten)",
            path.display()
        )));
    }
    let cfg = if quick {
        legfeas::bench::BenchConfig::quick()
    } else {
        legfeas::bench::BenchConfig::default()
    };
    let results = legfeas::bench::run(&cfg, filter)?;
    if results.is_empty() {
        return Err(Error::Usage(format!(
            "--filter {}: no workload matches",
            filter.unwrap_or_default()
        )));
    }
    let machine = legfeas::bench::machine();
    say!(
        "legfeas {} ({}) on {} ({} logical cores)\n",
        env!("CARGO_PKG_VERSION"),
        option_env!("LEGFEAS_GIT_COMMIT").unwrap_or("unknown commit"),
        machine["cpu"].as_str().unwrap_or("?"),
        machine["logical_cores"]
    );
    say_raw!("{}", legfeas::bench::table(&results));
    let v = legfeas::bench::to_json(&results, &cfg, machine);
    let text = serde_json::to_string_pretty(&v).expect("JSON values serialise");
    let mut f = std::fs::OpenOptions::new()
        .write(true)
        .create_new(true)
        .open(&path)
        .map_err(|e| {
            Error::Usage(format!(
                "--json {}: cannot create the file: {e}",
                path.display()
            ))
        })?;
    f.write_all(text.as_bytes())
        .map_err(|e| Error::Usage(format!("--json {}: {e}", path.display())))?;
    Ok(path)
}

fn eval(path: &std::path::Path, repeat: Option<usize>) -> Result<serde_json::Value, Error> {
    let problem = legfeas::app::read_problem(path)?;
    let mut ws = legfeas::eval::Workspace::default();
    let solution = legfeas::eval::solve(&problem, &mut ws);
    let mut out = legfeas::eval::to_json(&solution);
    if let Some(n) = repeat {
        if n == 0 {
            return Err(Error::Usage("--repeat: give at least 1 run".into()));
        }
        let mut times: Vec<f64> = (0..n)
            .map(|_| {
                let t = Instant::now();
                std::hint::black_box(legfeas::eval::solve(&problem, &mut ws));
                t.elapsed().as_secs_f64() * 1e6
            })
            .collect();
        times.sort_by(f64::total_cmp);
        let median = if n % 2 == 1 {
            times[n / 2]
        } else {
            0.5 * (times[n / 2 - 1] + times[n / 2])
        };
        out["timing"] = serde_json::json!({"runs": n, "median_us": median, "min_us": times[0]});
    }
    Ok(out)
}

/// Progress on stderr: a line rewritten in place on a terminal, plain log lines every few
/// seconds otherwise, nothing with --quiet.
struct Printer {
    tty: bool,
    quiet: bool,
    start: Instant,
    total_tasks: u64,
    state: Mutex<(Counts, Instant)>,
}

impl Printer {
    fn line(&self, c: &Counts) -> String {
        let el = self.start.elapsed().as_secs_f64();
        let rate = c.tasks as f64 / el.max(1e-9);
        let eta = if rate > 0.0 {
            (self.total_tasks.saturating_sub(c.tasks)) as f64 / rate
        } else {
            f64::NAN
        };
        let st: Vec<String> = c
            .by_status
            .iter()
            .map(|(k, v)| format!("{k} {v}"))
            .collect();
        format!(
            "{}/{} tasks, {:.0} tasks/s, ETA {:.0} s [{}]",
            c.tasks,
            self.total_tasks,
            rate,
            eta,
            st.join(", ")
        )
    }
}

impl Progress for Printer {
    fn chunk_done(&self, _chunk: u64, counts: &Counts) {
        if self.quiet {
            return;
        }
        let mut s = self.state.lock().unwrap();
        s.0.add(counts);
        let every = if self.tty { 0.2 } else { 5.0 };
        if s.1.elapsed().as_secs_f64() >= every {
            s.1 = Instant::now();
            let l = self.line(&s.0);
            if self.tty {
                tell_raw!("\r\x1b[2K{l}");
                let _ = std::io::stderr().flush();
            } else {
                tell!("legfeas: {l}");
            }
        }
    }
}

/// Prints an error the one way (shortened past a few lines: an error never floods the
/// terminal with the input it quotes) and gives the exit code of bad input.
fn fail(e: &Error) -> ExitCode {
    const MAX: usize = 2000;
    let e = e.to_string();
    if e.chars().count() > MAX {
        let head: String = e.chars().take(MAX).collect();
        tell!("legfeas: {head}… (message shortened)");
    } else {
        tell!("legfeas: {e}");
    }
    ExitCode::from(2)
}

/// glibc's allocator, tuned for a batch process: keep freed memory rather than give it back
/// to the system after every group of rows (by default a worker thread's heap shrinks and
/// grows again with each group: 662 `mprotect` calls in the 2000-region sweep, 11 with these
/// settings, each regrowth paid again in page faults), and serve the large buffers of a
/// Parquet part from the heap rather than from fresh `mmap`s. What is kept is bounded by the
/// run's own peak (a few tens of MB a thread).
fn tune_allocator() {
    #[cfg(all(target_os = "linux", target_env = "gnu"))]
    // SAFETY: `mallopt` only sets allocator parameters; it is called before any thread is
    // started, and an unaccepted value is ignored (its return value says so).
    unsafe {
        libc::mallopt(libc::M_MMAP_THRESHOLD, 32 << 20);
        libc::mallopt(libc::M_TRIM_THRESHOLD, 256 << 20);
        libc::mallopt(libc::M_TOP_PAD, 16 << 20);
    }
}

/// Writes `text` to stdout. A closed pipe (`legfeas eval … | head`) ends the process at
/// once, quietly and with success, as ripgrep and cargo do; any other failure to write is
/// said on stderr with exit code 2.
fn out(text: &str) {
    let mut o = std::io::stdout().lock();
    if let Err(e) = o.write_all(text.as_bytes()).and_then(|_| o.flush()) {
        if e.kind() != std::io::ErrorKind::BrokenPipe {
            let _ = writeln!(std::io::stderr(), "legfeas: cannot write the output: {e}");
            std::process::exit(2);
        }
        std::process::exit(0);
    }
}

fn main() -> ExitCode {
    tune_allocator();
    match command(Cli::parse().command) {
        Ok(code) => code,
        Err(e) => fail(&e),
    }
}

/// The plan's notes (not errors: e.g. a former analysis name), on stderr.
fn notes(plan: &legfeas::job::Plan) {
    for n in &plan.notes {
        tell!("legfeas: note: {n}");
    }
}

/// Runs one command; every error comes back here, to be printed the one way.
fn command(cmd: Command) -> Result<ExitCode, Error> {
    match cmd {
        Command::Eval { problem, repeat } => {
            let v = eval(&problem, repeat)?;
            say!(
                "{}",
                serde_json::to_string_pretty(&v).expect("JSON values serialise")
            );
        }
        Command::Model {
            command:
                ModelCommand::Import {
                    description,
                    srdf,
                    name,
                    out,
                },
        } => {
            let report =
                legfeas::app::models::import_model(&legfeas::app::models::ImportRequest {
                    description,
                    srdf,
                    name,
                    out,
                })?;
            say!("{report}");
        }
        Command::Model {
            command: ModelCommand::Show { model },
        } => say!("{}", legfeas::app::models::show_model(&model)?),
        Command::Plot { figure, out, force } => {
            let path = plot(figure, out, force)?;
            tell!("legfeas: wrote {}", path.display());
        }
        Command::Bench {
            filter,
            quick,
            json,
        } => {
            let path = bench(filter.as_deref(), quick, json)?;
            say!("\nwrote {}", path.display());
        }
        Command::Plan { job } => {
            let plan = plan_job(&job)?;
            notes(&plan);
            say_raw!("{}", plan.describe());
        }
        Command::Run {
            job,
            threads,
            output,
            shard_index,
            shard_count,
            restart,
            quiet,
        } => {
            let shard = legfeas::app::shard_of(shard_index, shard_count)?;
            let opts = RunOptions {
                threads,
                shard,
                output,
                restart,
            };
            // The plan's own parallel work (the CVT and the rounds of adaptive samples) keeps
            // to `--threads` too.
            let pool = legfeas::app::planning_pool(threads)?;
            let pool = pool.as_ref();
            // The job is parsed once: the plan gives the shard's task count and runs.
            let plan = legfeas::app::within(pool, || plan_job(&job))?;
            if !quiet {
                notes(&plan);
            }
            // (Adaptive samples: an upper bound, the rounds' capacity.)
            let total = plan
                .shard_chunks(shard.index, shard.count)
                .0
                .iter()
                .map(|r| {
                    (r.end * plan.chunk_size as u64).min(plan.n_tasks)
                        - (r.start * plan.chunk_size as u64).min(plan.n_tasks)
                })
                .sum();
            let printer = Printer {
                tty: std::io::stderr().is_terminal(),
                quiet,
                start: Instant::now(),
                total_tasks: total,
                state: Mutex::new((Counts::default(), Instant::now())),
            };
            let result = legfeas::app::within(pool, || run_plan(&plan, &opts, &printer));
            if printer.tty && !quiet {
                tell!();
            }
            let s = result?;
            if !quiet && s.counts.tasks == 0 && s.skipped == s.chunks {
                tell!(
                    "legfeas: already complete: all {} chunks of this shard were finished before, nothing to run -> {}",
                    s.chunks,
                    s.output.display()
                );
            } else if !quiet {
                let st: Vec<String> = s
                    .counts
                    .by_status
                    .iter()
                    .map(|(k, v)| format!("{k} {v}"))
                    .collect();
                tell!(
                    "legfeas: {} chunks ({} already done), {} tasks, {} rows in {:.1} s [{}] -> {}",
                    s.chunks,
                    s.skipped,
                    s.counts.tasks,
                    s.counts.rows,
                    printer.start.elapsed().as_secs_f64(),
                    st.join(", "),
                    s.output.display()
                );
            }
            if let Some(r) = s.waiting_for_round {
                tell!(
                    "legfeas: round {r} of the adaptive samples is planned from the results of the rounds before it, which other shards have not finished yet: run this shard again when they have (the Slurm recipe chains the rounds as dependent job arrays)"
                );
            }
            if let (false, Some(hint)) = (quiet, legfeas::app::uniform_failure(&s.counts)) {
                tell!("legfeas: {hint}");
            }
            if s.too_many_failures {
                tell!("legfeas: too many solver failures (above run.max_failed_fraction)");
                return Ok(ExitCode::from(1));
            }
        }
    }
    Ok(ExitCode::SUCCESS)
}
