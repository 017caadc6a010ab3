//! Engine overhead (criterion, one thread): the 4096-task HyQ job of
//! `benches/engine/hyq_feasible_4k.toml` run three ways —
//! * `compute_only`: the tasks' stances built, their regions and derived columns (margin,
//!   centroid, Chebyshev disc) computed in a plain loop, task inputs and model variants
//!   prepared beforehand: the numerical work alone;
//! * `engine_memory`: the engine (task decoding, model variants, records) into memory;
//! * `engine_parquet`: `app::run_job` end to end — planning, Parquet parts, manifest, locks;
//! * `encode_part`: the Parquet encoding alone — the job's rows (from `engine_memory`)
//!   appended chunk by chunk and written as one part into memory.
//!
//! `cargo bench --bench batch`; the overhead is the difference to `compute_only`.

use criterion::{criterion_group, criterion_main, Criterion};
use legfeas::app::{plan_job, run_job, RunOptions};
use legfeas::exec::{self, MemorySink, NoProgress};
use legfeas::feasibility::{compute_region, Backend, RegionWorkspace};
use legfeas::robot::stance::{build_stance, StanceOutcome};
use legfeas::store::Shard;
use std::path::Path;
use std::time::Duration;

fn benches(c: &mut Criterion) {
    let job = Path::new(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/benches/engine/hyq_feasible_4k.toml"
    ));
    let plan = plan_job(job).unwrap();
    let r = plan.regions();
    let model = r.model.build(&r.base_overrides).unwrap();
    let tasks: Vec<_> = (0..plan.n_tasks).map(|t| plan.task(t)).collect();
    let models: Vec<_> = tasks
        .iter()
        .map(|t| r.model.build(&t.overrides).unwrap())
        .collect();
    let specs: Vec<_> = tasks.iter().map(|t| plan.stance_spec(t)).collect();
    drop(model);
    let legfeas::analysis::Analysis::Local { kind, config } = &r.analyses[0] else {
        panic!("the example job's first analysis is a local region");
    };
    let (kind, config) = (*kind, *config);
    let mut g = c.benchmark_group("engine_4096_tasks");
    g.sample_size(10).measurement_time(Duration::from_secs(10));
    g.bench_function("compute_only", |b| {
        let mut ws = RegionWorkspace::new();
        b.iter(|| {
            for (m, s) in models.iter().zip(&specs) {
                if let StanceOutcome::Ready(ms) = build_stance(m, s) {
                    let r = compute_region(&ms.stance, kind, &config, &mut ws);
                    // The derived columns, as the engine computes them.
                    std::hint::black_box((
                        r.polygon.signed_distance([ms.com[0], ms.com[1]]),
                        r.polygon.centroid(),
                        r.polygon.chebyshev(Backend::Auto),
                    ));
                }
            }
        })
    });
    let chunks: Vec<u64> = (0..plan.n_chunks()).collect();
    g.bench_function("engine_memory", |b| {
        b.iter(|| {
            let sink = MemorySink::default();
            exec::run(&plan, &chunks, 1, &sink, &NoProgress).unwrap()
        })
    });
    let sink = MemorySink::default();
    exec::run(&plan, &chunks, 1, &sink, &NoProgress).unwrap();
    let records: Vec<exec::RegionRecord> = sink
        .0
        .into_inner()
        .unwrap()
        .into_iter()
        .flat_map(|(_, r)| match r {
            exec::Records::Regions(r) => r,
            exec::Records::Cycles(_) => unreachable!("a region job"),
        })
        .collect();
    let columns = legfeas::store::schema::regions_columns(&plan.extra_columns);
    let table =
        legfeas::store::part::Table::new(legfeas::store::schema::schema(&columns), vec![]).unwrap();
    // As a run's thread does: chunks of 8 rows appended, a row group whenever they fill one.
    g.bench_function("encode_part", |b| {
        b.iter(|| {
            let extra = |r: &exec::RegionRecord, k: usize| r.extra[k];
            legfeas::store::part::write(&table, &columns, "hyq", &extra, &records, 8)
                .unwrap()
                .len()
        })
    });
    let dir = std::env::temp_dir().join(format!("legfeas-bench-{}", std::process::id()));
    g.bench_function("engine_parquet", |b| {
        b.iter(|| {
            let _ = std::fs::remove_dir_all(&dir);
            let opts = RunOptions {
                threads: 1,
                shard: Shard { index: 0, count: 1 },
                output: Some(dir.clone()),
                restart: false,
            };
            run_job(job, &opts, &NoProgress).unwrap()
        })
    });
    g.finish();
    let _ = std::fs::remove_dir_all(&dir);
}

criterion_group!(batch, benches);
criterion_main!(batch);
