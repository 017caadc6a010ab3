//! The `legfeas` binary: argument parsing, file reading, timing, printing and exit codes
//! over the library's [`legfeas::eval`] contract. Exit 0 on an answer (an empty or
//! unbounded region is an answer), 2 on bad input or an I/O error.

use clap::{Parser, Subcommand};
use std::process::ExitCode;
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
}

fn eval(path: &std::path::Path, repeat: Option<usize>) -> Result<serde_json::Value, String> {
    let name = path.display();
    let text = std::fs::read_to_string(path)
        .map_err(|e| format!("{name}: cannot read the problem file: {e}"))?;
    let base = path.parent().map(|p| p.to_path_buf()).unwrap_or_default();
    let problem = legfeas::eval::parse_with(&text, &legfeas::io::FileModels { base })
        .map_err(|e| format!("{name}: {e}"))?;
    let mut ws = legfeas::eval::Workspace::default();
    let solution = legfeas::eval::solve(&problem, &mut ws);
    let mut out = legfeas::eval::to_json(&solution);
    if let Some(n) = repeat {
        if n == 0 {
            return Err("--repeat: give at least 1 run".into());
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

fn main() -> ExitCode {
    let cli = Cli::parse();
    match cli.command {
        Command::Eval { problem, repeat } => match eval(&problem, repeat) {
            Ok(v) => {
                println!(
                    "{}",
                    serde_json::to_string_pretty(&v).expect("JSON values serialise")
                );
                ExitCode::SUCCESS
            }
            Err(e) => {
                eprintln!("legfeas: {e}");
                ExitCode::from(2)
            }
        },
    }
}
