//! Layer 9 (store, edge) — may use: everything below, arrow, parquet, serde_json, `std::fs`.
//!
//! The output dataset of a job (SPEC §3):
//!
//! ```text
//! <output>/job.json                      the canonical job, its fingerprint (what resume compares)
//! <output>/job.toml                      the job file as given
//! <output>/<table>/part-<first>[-<last>].parquet  one part per group of chunks, one fixed
//!                                        schema ([`schema`]), written by [`part`]; the table
//!                                        is `regions` or `limit_cycles`
//! <output>/manifest/shard-<i>-of-<n>.jsonl  one line per written group, per shard
//! <output>/.staging/shard-<i>-of-<n>/     part files being written (outside the scanned tree)
//! <output>/.lock/shard-<i>-of-<n>         "pid host" of the run holding the shard
//! ```
//!
//! A part is written under `.staging` as it is encoded (from its group's first chunk),
//! synced, renamed into `regions/` (the folder synced) and only then recorded in the
//! manifest (also synced), so a reader never sees a partial file and
//! a chunk counts as finished only when both its part and its manifest line exist with the
//! right fingerprint. The job files are written and synced on a thread of their own while the
//! first chunks compute, and the first part waits for them.
//! A kill at any moment leaves at worst a stray staging file (deleted at the next start) or a
//! part without a manifest line (recomputed, and renamed over with identical content).

pub mod part;
pub mod rows;
pub mod schema;

use crate::exec::{ChunkSink, CycleRecord, Records, RegionRecord, SinkError};
use crate::job::plan::Work;
use crate::job::plan::{differences, CYCLES_TABLE, OUTPUT_SCHEMA_VERSION, REGIONS_TABLE};
use crate::job::Plan;
use parquet::arrow::ArrowWriter;
use parquet::file::metadata::KeyValue;
use std::collections::BTreeMap;
use std::fs::{self, File, OpenOptions};
use std::io::{BufWriter, Write};
use std::path::{Path, PathBuf};
use std::sync::Mutex;

/// A problem with the output directory or a write: the path and what to do.
#[derive(Debug, thiserror::Error)]
#[error("{path}: {message}")]
pub struct StoreError {
    pub path: String,
    pub message: String,
}

fn serr(path: &Path, message: impl Into<String>) -> StoreError {
    StoreError {
        path: path.display().to_string(),
        message: message.into(),
    }
}

/// The shard a run covers.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Shard {
    pub index: u64,
    pub count: u64,
}

impl Shard {
    pub(crate) fn tag(&self) -> String {
        format!("shard-{}-of-{}", self.index, self.count)
    }
}

/// The column table of a dataset's table.
enum Columns {
    Regions(Vec<schema::Column<RegionRecord>>),
    Cycles(Vec<schema::Column<CycleRecord>>),
}

/// An open output dataset for one shard of one plan.
pub struct Dataset {
    pub root: PathBuf,
    shard: Shard,
    staging: PathBuf,
    lock: PathBuf,
    manifest: Mutex<File>,
    /// The durable write of `job.json` and `job.toml`, started by [`Dataset::open`] and
    /// awaited before the first part is committed: the fsyncs overlap the first chunks.
    job_files: Mutex<Option<std::thread::JoinHandle<Result<(), StoreError>>>>,
    parts: part::Table,
    /// The job's chunk fingerprints, chunk size and task count: a chunk's fingerprint is
    /// computed when needed (a plan may have millions of chunks).
    fingerprints: crate::job::plan::ChunkFingerprints,
    chunk_size: u64,
    n_tasks: u64,
    columns: Columns,
    model_name: String,
    table: &'static str,
}

fn fsync_dir(p: &Path) {
    if let Ok(d) = File::open(p) {
        let _ = d.sync_all();
    }
}

fn hostname() -> String {
    fs::read_to_string("/proc/sys/kernel/hostname")
        .map(|s| s.trim().to_string())
        .ok()
        .filter(|h| !h.is_empty() && !h.contains(char::is_whitespace))
        .unwrap_or_else(|| "localhost".into())
}

/// A finished chunk as a manifest records it: its fingerprint and the part file holding it.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Finished {
    pub fingerprint: String,
    pub part: String,
}

/// Adaptive samples: each sample's answers (the plan's criterion on the deciding
/// analysis's rows), one per grid task, for every sample id below round `r`'s first, read
/// back from the dataset's rows (`None` where no row answered).
pub(crate) fn sample_answers(
    root: &Path,
    plan: &Plan,
    r: usize,
) -> Result<Vec<Vec<Option<f64>>>, StoreError> {
    use arrow_array::{Array, Float64Array, StringArray, UInt64Array};
    let s = plan.samples.as_ref().expect("adaptive samples");
    let a = s.adaptive.as_ref().expect("adaptive samples");
    let grid = plan.grid_tasks();
    let n_ids = s.ids(r).last().map_or(0, |i| i + 1);
    let mut out = vec![vec![None; grid as usize]; n_ids];
    let bad = |what: &str| {
        serr(
            root,
            format!("{REGIONS_TABLE}: the column {what} is missing or of another type"),
        )
    };
    let wanted = ["task_id", "analysis", "status", "margin_m"];
    for b in read_columns(root, REGIONS_TABLE, Some(&wanted))? {
        let col = |n: &str| b.column_by_name(n).ok_or_else(|| bad(n));
        let task = col("task_id")?
            .as_any()
            .downcast_ref::<UInt64Array>()
            .ok_or_else(|| bad("task_id"))?;
        let analysis = col("analysis")?
            .as_any()
            .downcast_ref::<StringArray>()
            .ok_or_else(|| bad("analysis"))?;
        let status = col("status")?
            .as_any()
            .downcast_ref::<StringArray>()
            .ok_or_else(|| bad("status"))?;
        let margin = col("margin_m")?
            .as_any()
            .downcast_ref::<Float64Array>()
            .ok_or_else(|| bad("margin_m"))?;
        for i in 0..b.num_rows() {
            if analysis.value(i) != a.analysis {
                continue;
            }
            let Some((q, local)) = plan.round_of(task.value(i)) else {
                continue;
            };
            let id = s.round_base(q) + (local / grid) as usize;
            if id < n_ids {
                let m = (!margin.is_null(i)).then(|| margin.value(i));
                out[id][(local % grid) as usize] = a.criterion.value(status.value(i), m);
            }
        }
    }
    Ok(out)
}

/// Adaptive samples, after the last round: `samples.parquet` next to the table, one row per
/// sample with its round, its coordinates (a column per sampled dimension, named by its
/// key), its cell volume in the final tessellation, and the samples among its neighbours
/// that answer differently (empty: its cell is certain). Written once (staged, synced,
/// renamed); its content is a pure function of the dataset, so any shard may write it.
pub(crate) fn write_samples(
    root: &Path,
    plan: &Plan,
    answers: &[Vec<Option<f64>>],
) -> Result<(), StoreError> {
    use arrow_array::{
        builder::{ListBuilder, UInt32Builder},
        ArrayRef, BooleanArray, Float64Array, RecordBatch, UInt32Array,
    };
    use std::sync::Arc;
    let path = root.join("samples.parquet");
    if path.exists() {
        return Ok(());
    }
    let s = plan.samples.as_ref().expect("adaptive samples");
    let d = s.dims.len();
    let ids = s.ids(plan.n_rounds());
    let criterion = s.adaptive.as_ref().expect("adaptive samples").criterion;
    let coords: Vec<Vec<f64>> = ids.iter().map(|&i| s.get(i)).collect();
    let unit = s.unit_points(&ids);
    let volume = s.box_volume();
    let vols = crate::geometry::cvt::cell_volumes(&unit, d, 200, s.seed ^ 0xF1A1);
    let disagree = |i: usize, j: usize| criterion.disagree(&answers[ids[i]], &answers[ids[j]]);
    let refinement = crate::geometry::cvt::refine_by(&unit, d, &disagree, 0, 1, 0);
    let mut cols: Vec<(String, ArrayRef)> = vec![
        (
            "sample_id".into(),
            Arc::new(UInt32Array::from_iter_values(ids.iter().map(|&i| i as u32))),
        ),
        (
            "sample_round".into(),
            Arc::new(UInt32Array::from_iter_values(
                ids.iter().map(|&i| s.round(i)),
            )),
        ),
    ];
    for (k, dim) in s.dims.iter().enumerate() {
        cols.push((
            dim.key.clone(),
            Arc::new(Float64Array::from_iter_values(coords.iter().map(|x| x[k]))),
        ));
    }
    cols.push((
        "cell_volume".into(),
        Arc::new(Float64Array::from_iter_values(
            vols.iter().map(|v| v * volume),
        )),
    ));
    cols.push((
        "uncertain".into(),
        Arc::new(BooleanArray::from_iter(
            refinement.disagreeing.iter().map(|v| Some(!v.is_empty())),
        )),
    ));
    let mut lists = ListBuilder::new(UInt32Builder::new());
    for v in &refinement.disagreeing {
        lists
            .values()
            .append_slice(&v.iter().map(|&j| ids[j] as u32).collect::<Vec<_>>());
        lists.append(true);
    }
    cols.push(("disagreeing_neighbours".into(), Arc::new(lists.finish())));
    let batch = RecordBatch::try_from_iter(cols).map_err(|e| serr(&path, e.to_string()))?;
    let tmp = root.join(".samples.parquet.tmp");
    let file = File::create(&tmp).map_err(|e| serr(&tmp, format!("cannot write: {e}")))?;
    let mut w =
        ArrowWriter::try_new(file, batch.schema(), None).map_err(|e| serr(&tmp, e.to_string()))?;
    w.write(&batch).map_err(|e| serr(&tmp, e.to_string()))?;
    let file = w.into_inner().map_err(|e| serr(&tmp, e.to_string()))?;
    file.sync_all()
        .map_err(|e| serr(&tmp, format!("cannot sync: {e}")))?;
    fs::rename(&tmp, &path).map_err(|e| serr(&path, format!("cannot rename into place: {e}")))?;
    fsync_dir(root);
    Ok(())
}

/// The part file of one chunk, or of a group of chunks written together (named by the
/// first and last chunk of the group).
pub fn part_name(first: u64, last: u64) -> String {
    if first == last {
        format!("part-{first:07}.parquet")
    } else {
        format!("part-{first:07}-{last:07}.parquet")
    }
}

/// The first chunk of a part file's name.
fn part_first_chunk(name: &str) -> Option<u64> {
    let stem = name.strip_prefix("part-")?.strip_suffix(".parquet")?;
    stem.split('-').next()?.parse().ok()
}

/// Reads the finished chunks of every shard's manifest: chunk → fingerprint and part. A
/// line is one chunk (`{"chunk", "fingerprint", "rows"}`, its part `part-<chunk>.parquet`)
/// or a group (`{"chunks": [..], "fingerprints": [..], "part", "rows"}`). A torn last line (a
/// kill during the append) is ignored.
pub fn finished_chunks(root: &Path) -> BTreeMap<u64, Finished> {
    let mut done = BTreeMap::new();
    let Ok(entries) = fs::read_dir(root.join("manifest")) else {
        return done;
    };
    let mut files: Vec<PathBuf> = entries.filter_map(|e| e.ok().map(|e| e.path())).collect();
    files.sort();
    for f in files {
        let Ok(text) = fs::read_to_string(&f) else {
            continue;
        };
        for line in text.lines() {
            let Ok(v) = serde_json::from_str::<serde_json::Value>(line) else {
                continue;
            };
            if let (Some(c), Some(fp)) = (v["chunk"].as_u64(), v["fingerprint"].as_str()) {
                done.insert(
                    c,
                    Finished {
                        fingerprint: fp.to_string(),
                        part: part_name(c, c),
                    },
                );
            } else if let (Some(cs), Some(fps), Some(part)) = (
                v["chunks"].as_array(),
                v["fingerprints"].as_array(),
                v["part"].as_str(),
            ) {
                for (c, fp) in cs.iter().zip(fps) {
                    if let (Some(c), Some(fp)) = (c.as_u64(), fp.as_str()) {
                        let part = part.to_string();
                        done.insert(
                            c,
                            Finished {
                                fingerprint: fp.to_string(),
                                part,
                            },
                        );
                    }
                }
            }
        }
    }
    done
}

/// Every record batch of a dataset's `table`, part by part in chunk order (the parts a
/// reader sees: staging files are not among them).
pub(crate) fn read_table(
    root: &Path,
    table: &str,
) -> Result<Vec<arrow_array::RecordBatch>, StoreError> {
    read_columns(root, table, None)
}

/// [`read_table`], only the top-level `columns` when given.
pub(crate) fn read_columns(
    root: &Path,
    table: &str,
    columns: Option<&[&str]>,
) -> Result<Vec<arrow_array::RecordBatch>, StoreError> {
    use parquet::arrow::arrow_reader::ParquetRecordBatchReaderBuilder;
    use parquet::arrow::ProjectionMask;
    let dir = root.join(table);
    let mut parts: Vec<PathBuf> = fs::read_dir(&dir)
        .map_err(|e| serr(root, format!("not a legfeas dataset (no {table}/: {e})")))?
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| p.extension().is_some_and(|x| x == "parquet"))
        .collect();
    parts.sort();
    let mut out = Vec::new();
    for p in parts {
        let f = File::open(&p).map_err(|e| serr(&p, e.to_string()))?;
        let reader = ParquetRecordBatchReaderBuilder::try_new(f)
            .and_then(|b| match columns {
                Some(c) => {
                    let mask = ProjectionMask::columns(b.parquet_schema(), c.iter().copied());
                    b.with_projection(mask).build()
                }
                None => b.build(),
            })
            .map_err(|e| serr(&p, e.to_string()))?;
        for batch in reader {
            out.push(batch.map_err(|e| serr(&p, e.to_string()))?);
        }
    }
    Ok(out)
}

/// Refuses to write beside a live run of another shard layout (another `--shard-count`): its
/// chunks and ours overlap, and its groups would duplicate ours. Runs of one layout own
/// disjoint chunk ranges.
fn check_layouts(root: &Path, shard: &Shard) -> Result<(), StoreError> {
    let Ok(entries) = fs::read_dir(root.join(".lock")) else {
        return Ok(());
    };
    for e in entries.filter_map(|e| e.ok()) {
        let name = e.file_name().to_string_lossy().to_string();
        let Some(count) = name
            .strip_prefix("shard-")
            .and_then(|r| r.split_once("-of-"))
            .and_then(|(_, c)| c.parse::<u64>().ok())
        else {
            continue;
        };
        if count == shard.count {
            continue;
        }
        let text = fs::read_to_string(e.path()).unwrap_or_default();
        if let Some((pid, host)) = lock_owner(&text) {
            if host != hostname() || process_alive(&pid.to_string()) {
                return Err(serr(
                    root,
                    format!("{name}: a run with --shard-count {count} is writing this output (pid {pid} on {}); runs of different shard counts would compute the same chunks: wait for it, or run with --shard-count {count}", crate::bounds::echo(&host)),
                ));
            }
        }
    }
    Ok(())
}

/// Removes the part files of this shard's chunk range that no manifest line names: what a
/// kill between a part's rename and its manifest line leaves (its chunks are run again, and
/// their new group must not duplicate its rows). Only this shard writes into its range.
fn remove_orphan_parts(root: &Path, table: &str, range: crate::job::plan::ChunkSet) {
    let named: std::collections::BTreeSet<String> = finished_chunks(root)
        .into_values()
        .map(|f| f.part)
        .collect();
    let Ok(entries) = fs::read_dir(root.join(table)) else {
        return;
    };
    for e in entries.filter_map(|e| e.ok()) {
        let name = e.file_name().to_string_lossy().to_string();
        if let Some(first) = part_first_chunk(&name) {
            if range.contains(&first) && !named.contains(&name) {
                let _ = fs::remove_file(e.path());
            }
        }
    }
}

impl Dataset {
    /// Opens (or creates) the output of `plan` for `shard`. Refuses, before touching anything,
    /// a directory that holds another job's results (naming the differences) or files that are
    /// not a legfeas output, unless `restart` (which deletes the previous results of this
    /// output). Takes the shard's lock.
    pub fn open(
        plan: &Plan,
        root: &Path,
        shard: Shard,
        restart: bool,
    ) -> Result<Dataset, StoreError> {
        let job_json = root.join("job.json");
        if root.exists() {
            // Scanned before job.json is looked for: another shard starting on the same fresh
            // output may rename its job.json into place meanwhile, and a scan that sees it
            // must take the branch that reads it.
            let foreign = fs::read_dir(root)
                .map(|mut d| d.next().is_some())
                .unwrap_or(false)
                && !only_scaffolding(root);
            if job_json.exists() {
                let old: serde_json::Value = fs::read_to_string(&job_json)
                    .ok()
                    .and_then(|t| serde_json::from_str(&t).ok())
                    .ok_or_else(|| serr(&job_json, "unreadable; it is not a legfeas output (choose another output, or remove it)"))?;
                if old["fingerprint"].as_str() != Some(plan.fingerprint.as_str()) {
                    if !restart {
                        let mut diff = differences(&old["job"], &plan.canonical);
                        if diff.len() > 5 {
                            let n = diff.len() - 5;
                            diff.truncate(5);
                            diff.push(format!("{n} more"));
                        }
                        if diff.is_empty() {
                            diff.push(
                                "the model files, the engine version or the output schema changed"
                                    .into(),
                            );
                        }
                        return Err(serr(
                            root,
                            format!(
                                "holds the results of another job ({}); run with --restart to replace them, or choose another output",
                                diff.join("; ")
                            ),
                        ));
                    }
                    for d in [REGIONS_TABLE, CYCLES_TABLE, "manifest", ".staging"] {
                        let _ = fs::remove_dir_all(root.join(d));
                    }
                    let _ = fs::remove_file(&job_json);
                }
            } else if foreign {
                return Err(serr(
                    root,
                    "exists and is not a legfeas output (no job.json); choose another output",
                ));
            }
        }
        for d in [plan.table(), "manifest", ".staging", ".lock"] {
            fs::create_dir_all(root.join(d))
                .map_err(|e| serr(&root.join(d), format!("cannot create: {e}")))?;
        }
        // The lock of this shard.
        let lock = root.join(".lock").join(shard.tag());
        take_lock(&lock, &shard)?;
        if let Err(e) = check_layouts(root, &shard) {
            let _ = fs::remove_file(&lock);
            return Err(e);
        }
        remove_orphan_parts(
            root,
            plan.table(),
            plan.shard_chunks(shard.index, shard.count),
        );
        // The job as given and as resolved, written (and synced) on a thread of its own while
        // the first chunks compute; no part is committed before they are durable. A kill
        // before the rename of job.json leaves only scaffolding (the next run starts over); a
        // kill between the two renames leaves job.json without job.toml: the job as given
        // is never lost.
        let mut files = Vec::new();
        if !job_json.exists() {
            let v = serde_json::json!({
                "name": plan.name,
                "fingerprint": plan.fingerprint,
                "engine_version": env!("CARGO_PKG_VERSION"),
                "schema_version": OUTPUT_SCHEMA_VERSION,
                "job": plan.canonical,
            });
            files.push((job_json, serde_json::to_vec_pretty(&v).unwrap()));
        }
        let job_toml = root.join("job.toml");
        if !job_toml.exists() {
            files.push((job_toml, plan.job_text.clone().into_bytes()));
        }
        let job_files = if files.is_empty() {
            None
        } else {
            let dir = root.to_path_buf();
            let files = std::sync::Arc::new(files);
            let f = files.clone();
            match std::thread::Builder::new()
                .name("legfeas-job-files".into())
                .spawn(move || write_atomic_all(&dir, &f))
            {
                Ok(h) => Some(h),
                // No thread to spare: written here and now.
                Err(_) => {
                    write_atomic_all(root, &files)?;
                    None
                }
            }
        };
        remove_stray_temporaries(root);
        // Stray staging files of this shard (a kill during a write).
        let staging = root.join(".staging").join(shard.tag());
        let _ = fs::remove_dir_all(&staging);
        fs::create_dir_all(&staging).map_err(|e| serr(&staging, format!("cannot create: {e}")))?;
        let mpath = root.join("manifest").join(format!("{}.jsonl", shard.tag()));
        let mut manifest = OpenOptions::new()
            .create(true)
            .append(true)
            .open(&mpath)
            .map_err(|e| serr(&mpath, format!("cannot open: {e}")))?;
        // A kill during an append leaves a torn last line: end it, so that the next line is
        // read on its own (the torn one is ignored and its chunk recomputed).
        let torn = fs::read(&mpath)
            .map(|b| b.last().is_some_and(|c| *c != b'\n'))
            .unwrap_or(false);
        if torn {
            manifest
                .write_all(b"\n")
                .map_err(|e| serr(&mpath, format!("cannot write: {e}")))?;
        }
        let meta = vec![
            KeyValue::new("legfeas.job".into(), plan.job_text.clone()),
            KeyValue::new(
                "legfeas.engine_version".into(),
                env!("CARGO_PKG_VERSION").to_string(),
            ),
            KeyValue::new(
                "legfeas.schema_version".into(),
                OUTPUT_SCHEMA_VERSION.to_string(),
            ),
            KeyValue::new("legfeas.model".into(), plan.model_name.clone()),
            KeyValue::new("legfeas.model_sha256".into(), plan.model_hash.clone()),
            KeyValue::new("legfeas.seed".into(), plan.seed.to_string()),
            KeyValue::new("legfeas.job_fingerprint".into(), plan.fingerprint.clone()),
        ];
        let columns = match plan.work {
            Work::Regions(_) => Columns::Regions(schema::regions_columns(&plan.extra_columns)),
            Work::Cycles(_) => Columns::Cycles(schema::cycles_columns()),
        };
        let schema = match &columns {
            Columns::Regions(c) => schema::schema(c),
            Columns::Cycles(c) => schema::schema(c),
        };
        let parts = part::Table::new(schema, meta)
            .map_err(|e| serr(root, format!("the output schema: {e}")))?;
        Ok(Dataset {
            root: root.to_path_buf(),
            shard,
            staging,
            lock,
            manifest: Mutex::new(manifest),
            job_files: Mutex::new(job_files),
            parts,
            fingerprints: crate::job::plan::ChunkFingerprints::new(&plan.fingerprint),
            chunk_size: plan.chunk_size as u64,
            n_tasks: plan.n_tasks,
            columns,
            model_name: plan.model_name.clone(),
            table: plan.table(),
        })
    }

    fn chunk_fingerprint(&self, c: u64) -> String {
        let lo = c * self.chunk_size;
        self.fingerprints
            .of(c, lo..(lo + self.chunk_size).min(self.n_tasks))
    }

    /// Chunks of this shard still to run: those without both a manifest line with the right
    /// fingerprint and their part file.
    pub(crate) fn pending(&self, plan: &Plan) -> Vec<u64> {
        self.pending_of(plan.shard_chunks(self.shard.index, self.shard.count).iter())
    }

    /// Of `chunks`, those still to run (of any shard: a finished chunk is finished whoever
    /// wrote it).
    pub(crate) fn pending_of(&self, chunks: impl Iterator<Item = u64>) -> Vec<u64> {
        let done = finished_chunks(&self.root);
        chunks
            .filter(|c| {
                !done.get(c).is_some_and(|f| {
                    f.fingerprint == self.chunk_fingerprint(*c)
                        && self.root.join(self.table).join(&f.part).exists()
                })
            })
            .collect()
    }

    /// Releases the shard's lock; the last shard out also removes the then empty `.lock` and
    /// `.staging` folders (`remove_dir` removes only an empty folder, so a running shard's
    /// lock or parts are never touched), leaving a finished dataset clean.
    ///
    /// Fails only if the job files could not be written (when no part was committed to
    /// report it).
    pub fn close(self) -> Result<(), StoreError> {
        let job_files = self.job_files_written();
        let _ = fs::remove_file(&self.lock);
        let _ = fs::remove_dir(&self.staging);
        let _ = fs::remove_dir(self.root.join(".staging"));
        let _ = fs::remove_dir(self.root.join(".lock"));
        job_files
    }

    /// Waits for the write of the job files started by [`Dataset::open`] (once; later calls
    /// return at once).
    fn job_files_written(&self) -> Result<(), StoreError> {
        match self.job_files.lock().unwrap().take() {
            None => Ok(()),
            Some(h) => h.join().unwrap_or_else(|_| {
                Err(serr(
                    &self.root.join("job.json"),
                    "the thread writing it panicked",
                ))
            }),
        }
    }
}

/// The owner of a lock file as written by [`take_lock`]: `"<pid> <host>"`.
fn lock_owner(text: &str) -> Option<(u32, String)> {
    let mut it = text.split_whitespace();
    let pid = it.next()?.parse().ok()?;
    let host = it.next()?.to_string();
    it.next().is_none().then_some((pid, host))
}

/// Takes the lock of a shard. The owner is written under a temporary name and hard-linked
/// into place, so a lock file always holds its owner in full: a kill leaves either no lock or
/// a complete one (and a stray temporary, removed at the next start). A lock speaks for a
/// running process, and no process survives a power loss, so it is not synced: a lock that
/// a power loss left empty or unreadable as an owner (or that a full disk or a crashed older
/// engine left) is stale, as is one whose owner is not running on this host. A stale lock
/// is moved aside (one rename, so two runs cannot both break it) and taken anew.
fn take_lock(lock: &Path, shard: &Shard) -> Result<(), StoreError> {
    let me = format!("{} {}", std::process::id(), hostname());
    let tmp = lock.with_file_name(format!(".{}.{}.tmp", shard.tag(), std::process::id()));
    let write_tmp = || -> std::io::Result<()> {
        let mut f = File::create(&tmp)?;
        f.write_all(me.as_bytes())
    };
    // The `.lock` folder may have just been removed by a shard that finished the dataset
    // (see [`Dataset::close`]): make it again once.
    write_tmp()
        .or_else(|e| {
            if e.kind() != std::io::ErrorKind::NotFound {
                return Err(e);
            }
            if let Some(dir) = lock.parent() {
                fs::create_dir_all(dir)?;
            }
            write_tmp()
        })
        .map_err(|e| serr(&tmp, format!("cannot write the lock: {e}")))?;
    let result = (|| {
        for _ in 0..3 {
            match fs::hard_link(&tmp, lock) {
                Ok(()) => return Ok(()),
                Err(e) if e.kind() == std::io::ErrorKind::AlreadyExists => {}
                Err(e) => return Err(serr(lock, format!("cannot take the lock: {e}"))),
            }
            let held = match fs::read(lock) {
                Ok(b) => b,
                Err(e) if e.kind() == std::io::ErrorKind::NotFound => continue,
                Err(e) => return Err(serr(lock, format!("cannot read the lock: {e}"))),
            };
            let text = String::from_utf8_lossy(&held).to_string();
            if let Some((pid, host)) = lock_owner(&text) {
                if host != hostname() || process_alive(&pid.to_string()) {
                    return Err(serr(
                        lock,
                        format!("{} of this output is held by another run (pid {pid} on {}); wait for it, or delete the lock if no run is active", shard.tag(), crate::bounds::echo(&host)),
                    ));
                }
            }
            // Stale: move it aside and check that what moved is what was judged stale (a
            // run may have broken it and taken it in between; then it is put back).
            let aside =
                lock.with_file_name(format!(".{}.stale.{}", shard.tag(), std::process::id()));
            if fs::rename(lock, &aside).is_err() {
                continue;
            }
            let moved = fs::read(&aside).unwrap_or_default();
            if moved != held {
                let _ = fs::hard_link(&aside, lock);
                let _ = fs::remove_file(&aside);
                continue;
            }
            let _ = fs::remove_file(&aside);
        }
        Err(serr(
            lock,
            format!("{} of this output: the lock changed hands while it was taken; another run is starting — wait for it", shard.tag()),
        ))
    })();
    let _ = fs::remove_file(&tmp);
    result
}

/// Removes the temporaries (`*.<pid>.tmp`, stale locks moved aside) of processes that are
/// not running: what a kill during a write leaves in the output's root and `.lock`.
fn remove_stray_temporaries(root: &Path) {
    for dir in [root.to_path_buf(), root.join(".lock")] {
        let Ok(entries) = fs::read_dir(&dir) else {
            continue;
        };
        for e in entries.filter_map(|e| e.ok()) {
            let name = e.file_name().to_string_lossy().to_string();
            let pid = if let Some(stem) = name.strip_suffix(".tmp") {
                stem.rsplit('.').next()
            } else if name.contains(".stale.") {
                name.rsplit('.').next()
            } else {
                None
            };
            if let Some(pid) = pid.filter(|p| p.parse::<u32>().is_ok()) {
                if pid != std::process::id().to_string() && !process_alive(pid) {
                    let _ = fs::remove_file(e.path());
                }
            }
        }
    }
}

/// Is the local process `pid` running? A zombie (killed, not yet reaped — its parent died
/// too) holds no lock.
fn process_alive(pid: &str) -> bool {
    match fs::read_to_string(format!("/proc/{pid}/stat")) {
        // The state follows the command name, which is in parentheses and may hold spaces.
        Ok(stat) => stat
            .rsplit_once(')')
            .and_then(|(_, rest)| rest.split_whitespace().next())
            .is_some_and(|state| state != "Z" && state != "X"),
        Err(_) => false,
    }
}

/// True when `root` holds nothing but what [`Dataset::open`] creates before `job.json` is in
/// place: another shard of the same run is creating the output right now.
fn only_scaffolding(root: &Path) -> bool {
    fs::read_dir(root).is_ok_and(|d| {
        d.filter_map(|e| e.ok()).all(|e| {
            let n = e.file_name().to_string_lossy().to_string();
            matches!(
                n.as_str(),
                REGIONS_TABLE | CYCLES_TABLE | "manifest" | ".staging" | ".lock"
            ) || (n.starts_with("job.json.") || n.starts_with("job.toml.")) && n.ends_with(".tmp")
        })
    })
}

/// Writes each `(path, bytes)` of folder `dir` atomically and durably: every file under a
/// temporary name and synced, then renamed into place in order, then the folder synced once.
fn write_atomic_all(dir: &Path, files: &[(PathBuf, Vec<u8>)]) -> Result<(), StoreError> {
    let tmp = |path: &Path| {
        // A per-process temporary name: shards starting together write the same file at once.
        let mut name = path.file_name().unwrap_or_default().to_os_string();
        name.push(format!(".{}.tmp", std::process::id()));
        path.with_file_name(name)
    };
    for (path, bytes) in files {
        let t = tmp(path);
        let mut f = File::create(&t).map_err(|e| serr(&t, format!("cannot write: {e}")))?;
        f.write_all(bytes)
            .and_then(|_| f.sync_all())
            .map_err(|e| serr(&t, format!("cannot write: {e}")))?;
    }
    for (path, _) in files {
        fs::rename(tmp(path), path)
            .map_err(|e| serr(path, format!("cannot rename into place: {e}")))?;
    }
    fsync_dir(dir);
    Ok(())
}

/// What a thread holds of a part: its chunks (with their row counts) and the part's
/// writer, into its staging file (created with the group's first chunk) through a buffer of
/// `OUT_BYTES` (the Parquet writer writes each column chunk by itself: ~60 small writes a
/// part otherwise).
pub struct PartGroup {
    chunks: Vec<(u64, usize)>,
    /// The staging file and the part being written into it, once the group has a chunk.
    part: Option<(PathBuf, part::PartWriter<BufWriter<File>>)>,
}

/// The buffer between a part's encoder and its staging file.
const OUT_BYTES: usize = 64 << 10;

impl Dataset {
    /// Appends a chunk's records to the group's part, opening its staging file first if the
    /// group has none.
    fn append(
        &self,
        group: &mut PartGroup,
        chunk: u64,
        records: &Records,
    ) -> Result<(), StoreError> {
        let model = self.model_name.as_str();
        if group.part.is_none() {
            // (Named by its first chunk: the part's name, by its last, is not known yet.)
            let tmp = self.staging.join(format!("part-{chunk:07}.tmp"));
            let file = File::create(&tmp).map_err(|e| serr(&tmp, format!("cannot write: {e}")))?;
            let out = BufWriter::with_capacity(OUT_BYTES, file);
            let w = match &self.columns {
                Columns::Regions(c) => part::PartWriter::new(&self.parts, c, out),
                Columns::Cycles(c) => part::PartWriter::new(&self.parts, c, out),
            };
            let w = w.map_err(|e| {
                let _ = fs::remove_file(&tmp);
                serr(&tmp, parquet_message(&e))
            })?;
            group.part = Some((tmp, w));
        }
        let (tmp, w) = group.part.as_mut().expect("opened above");
        match (&self.columns, records) {
            (Columns::Regions(c), Records::Regions(r)) => {
                w.append(c, model, &|x: &RegionRecord, k| x.extra[k], r)
            }
            (Columns::Cycles(c), Records::Cycles(r)) => {
                w.append(c, model, &|_: &CycleRecord, _| f64::NAN, r)
            }
            _ => Err(parquet::errors::ParquetError::General(
                "records of another table".into(),
            )),
        }
        .map_err(|e| {
            serr(
                tmp,
                format!("the rows of chunk {chunk}: {}", parquet_message(&e)),
            )
        })
    }
}

/// A Parquet error as a user reads it: an I/O error's own message (`No space left on
/// device`), not the crate's wrapping of it.
fn parquet_message(e: &parquet::errors::ParquetError) -> String {
    use parquet::errors::ParquetError as P;
    match e {
        P::External(inner) => match inner.downcast_ref::<std::io::Error>() {
            Some(io) => format!("cannot write: {io}"),
            None => format!("cannot write: {inner}"),
        },
        P::General(m) => m.clone(),
        other => other.to_string(),
    }
}

impl ChunkSink for Dataset {
    type Group = PartGroup;

    fn new_group(&self) -> PartGroup {
        PartGroup {
            chunks: Vec::new(),
            part: None,
        }
    }

    fn push(&self, group: &mut PartGroup, chunk: u64, records: Records) -> Result<(), SinkError> {
        let rows = records.len();
        if let Err(e) = self.append(group, chunk, &records) {
            // The part is dropped with its chunks' rows (the run stops; they stay pending).
            group.chunks.clear();
            if let Some((tmp, _)) = group.part.take() {
                let _ = fs::remove_file(&tmp);
            }
            return Err(e.into());
        }
        group.chunks.push((chunk, rows));
        Ok(())
    }

    /// One part file for the group (staged, synced, renamed into place, the folder synced),
    /// then one manifest line naming every chunk of it (appended, synced): a kill before the
    /// line leaves a part that no line names, removed when the shard next opens.
    fn write_group(&self, group: &mut PartGroup) -> Result<(), SinkError> {
        let chunks = std::mem::take(&mut group.chunks);
        // (A group with a chunk has its staging file.)
        let (Some(first), Some(last), Some((tmp, w))) =
            (chunks.first(), chunks.last(), group.part.take())
        else {
            return Ok(());
        };
        let name = part_name(first.0, last.0);
        let model = self.model_name.as_str();
        let file = w
            .finish(model)
            .map_err(|e| parquet_message(&e))
            .and_then(|out| {
                out.into_inner()
                    .map_err(|e| format!("cannot write: {}", e.error()))
            })
            .map_err(|e| {
                let _ = fs::remove_file(&tmp);
                serr(
                    &tmp,
                    format!("writing the part of chunks {}–{}: {e}", first.0, last.0),
                )
            })?;
        file.sync_all()
            .map_err(|e| serr(&tmp, format!("cannot sync: {e}")))?;
        // No part is visible before the job it belongs to is durable.
        self.job_files_written()?;
        let dest = self.root.join(self.table).join(&name);
        fs::rename(&tmp, &dest)
            .map_err(|e| serr(&dest, format!("cannot rename into place: {e}")))?;
        fsync_dir(&self.root.join(self.table));
        let rows: usize = chunks.iter().map(|(_, r)| r).sum();
        let line = if chunks.len() == 1 {
            serde_json::json!({"chunk": first.0, "fingerprint": self.chunk_fingerprint(first.0), "rows": rows})
        } else {
            let chunks: Vec<u64> = chunks.iter().map(|(c, _)| *c).collect();
            let fps: Vec<String> = chunks.iter().map(|c| self.chunk_fingerprint(*c)).collect();
            serde_json::json!({"chunks": chunks, "fingerprints": fps, "part": name, "rows": rows})
        };
        let mut m = self.manifest.lock().unwrap();
        m.write_all(format!("{line}\n").as_bytes())
            .and_then(|_| m.sync_data())
            .map_err(|e| serr(&self.root.join("manifest"), e.to_string()))?;
        Ok(())
    }
}
