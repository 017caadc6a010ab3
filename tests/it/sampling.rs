//! `[samples]` in jobs: uniform and CVT samples of stance dimensions, their columns, their
//! values against an independent computation, and their determinism across threads and
//! shards.

use crate::batch::{bin, field, num, rows, run, run_job, run_shards, tmp};

/// The small HyQ job of the batch tests with one axis (two payloads) and chunks of 5.
fn stance() -> String {
    crate::batch::SMALL.replace("\"torque_scale.kfe\" = [1.0, 0.5]\n", "")
        + "\n[run]\nchunk_size = 5\n"
}

/// The sampled dimensions of the tests, sorted by key (the order of a sample's coordinates),
/// with the column that shows each.
const DIMS: [(&str, [f64; 2], &str); 5] = [
    ("feet.lf.dx", [-0.08, 0.08], "foot_lf_dx_m"),
    ("mu", [0.4, 0.9], "mu"),
    ("terrain.pitch", [-0.2, 0.2], "terrain_pitch_rad"),
    ("trunk.x", [-0.1, 0.1], "trunk_x_m"),
    ("trunk.z", [0.52, 0.62], "trunk_z_m"),
];

fn job(method: &str, n: usize) -> String {
    let mut s = format!(
        "{}\n[samples]\nmethod = \"{method}\"\nn = {n}\nseed = 3\n\n[samples.ranges]\n",
        stance()
    );
    for (k, r, _) in DIMS {
        s.push_str(&format!("\"{k}\" = [{}, {}]\n", r[0], r[1]));
    }
    s
}

/// SplitMix64's `k`-th output (from 0) for `seed`, written out from the published
/// algorithm (Steele, Lea, Flood 2014), independently of the crate's.
fn splitmix(seed: u64, k: u64) -> u64 {
    let mut z = seed.wrapping_add((k + 1).wrapping_mul(0x9E37_79B9_7F4A_7C15));
    z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    z ^ (z >> 31)
}

/// A CVT job: 24 samples of five stance dimensions × 2 payloads. The same rows on 1 and 2
/// threads and on 3 shards; every sampled value in its range and in its column; the cell
/// volumes positive and summing to the box's volume; the samples spread over each range;
/// and a sampled row's region equal, bit for bit, to `legfeas eval` of the stance its
/// columns describe.
#[test]
fn cvt_samples_agree_on_threads_and_shards_and_with_eval() {
    let dir = tmp("cvt");
    let path = dir.join("cvt.toml");
    std::fs::write(&path, job("cvt", 24)).unwrap();
    let p = path.to_str().unwrap();
    let (one, two, shards) = (dir.join("one"), dir.join("two"), dir.join("shards"));
    assert_eq!(run_job(p, "1", &one).0, 0);
    assert_eq!(run_job(p, "2", &two).0, 0);
    run_shards(p, 3, &shards);
    let a = rows(&one);
    assert_eq!(a.len(), 48);
    assert!(a == rows(&two), "1 and 2 threads differ");
    assert!(a == rows(&shards), "1 and 3 shards differ");

    let box_volume: f64 = DIMS.iter().map(|(_, r, _)| r[1] - r[0]).product();
    let mut volume = 0.0;
    let mut seen = std::collections::BTreeSet::new();
    for r in a.iter().filter(|r| num(r, "payload_kg") == 0.0) {
        let id: u32 = field(r, "sample_id").parse().unwrap();
        assert!(seen.insert(id), "sample {id} twice");
        assert_eq!(field(r, "sample_round"), "0");
        let v = num(r, "cell_volume");
        assert!(v > 0.0, "{r}");
        volume += v;
        for (_, range, col) in DIMS {
            let x = num(r, col);
            assert!(range[0] <= x && x <= range[1], "{col} = {x}");
        }
    }
    assert_eq!(seen.len(), 24);
    assert!(
        (volume - box_volume).abs() < 1e-12 * box_volume,
        "{volume} vs {box_volume}"
    );
    // Spread: in every dimension the samples reach into both outer quarters of the range.
    for (_, range, col) in DIMS {
        let xs: Vec<f64> = a.iter().map(|r| num(r, col)).collect();
        let (lo, hi) = xs
            .iter()
            .fold((f64::INFINITY, f64::NEG_INFINITY), |(l, h), &x| {
                (l.min(x), h.max(x))
            });
        let q = 0.25 * (range[1] - range[0]);
        assert!(
            lo < range[0] + q && hi > range[1] - q,
            "{col}: [{lo}, {hi}]"
        );
    }

    // One sampled row against eval of the stance its columns give.
    let r = a
        .iter()
        .find(|r| field(r, "status") == "ok" && num(r, "payload_kg") == 20.0)
        .unwrap();
    let (x, z, mu, pitch, dx) = (
        num(r, "trunk_x_m"),
        num(r, "trunk_z_m"),
        num(r, "mu"),
        num(r, "terrain_pitch_rad"),
        num(r, "foot_lf_dx_m"),
    );
    let normal = [pitch.sin(), 0.0, pitch.cos()];
    let contact = |limb: &str, p: [f64; 3]| serde_json::json!({"limb": limb, "position": p, "mu": mu, "normal": normal});
    let problem = serde_json::json!({
        "kind": "feasible", "model": "hyq",
        "trunk": {"position": [x, 0.0, z]},
        "payload": {"mass": 20.0},
        "contacts": [
            contact("lf", [0.37 + dx, 0.33, 0.0]),
            contact("rf", [0.37, -0.33, 0.0]),
            contact("lh", [-0.37, 0.33, 0.0]),
            contact("rh", [-0.37, -0.33, 0.0]),
        ]
    });
    let pj = dir.join("p.json");
    std::fs::write(&pj, problem.to_string()).unwrap();
    let o = bin().args(["eval", pj.to_str().unwrap()]).output().unwrap();
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    let area = v["area"].as_f64().unwrap();
    assert_eq!(
        area.to_bits(),
        num(r, "area_m2").to_bits(),
        "eval {area}, job {}",
        num(r, "area_m2")
    );
}

/// Uniform samples of several dimensions: sample `i`'s coordinate `k` (dimensions sorted by
/// key) is SplitMix64's output `d·i + k` from the seed, mapped onto the range as
/// `lo + (hi − lo)·(u >> 11)/2⁵³`; no cell volume. `plot samples` draws them by answer.
#[test]
fn uniform_samples_are_the_seeded_draws() {
    let dir = tmp("uniform");
    let path = dir.join("u.toml");
    std::fs::write(&path, job("uniform", 7)).unwrap();
    let out = dir.join("out");
    let (code, err) = run_job(path.to_str().unwrap(), "2", &out);
    assert_eq!(code, 0, "{err}");
    let a = rows(&out);
    assert_eq!(a.len(), 14);
    let d = DIMS.len() as u64;
    for r in &a {
        let i: u64 = field(r, "sample_id").parse().unwrap();
        assert_eq!(field(r, "cell_volume"), "null");
        for (k, (_, range, col)) in DIMS.iter().enumerate() {
            let u = (splitmix(3, d * i + k as u64) >> 11) as f64 / (1u64 << 53) as f64;
            let want = range[0] + (range[1] - range[0]) * u;
            // Foot offsets are added to a zero offset, the others set: both exact.
            assert_eq!(num(r, col).to_bits(), want.to_bits(), "{col} of sample {i}");
        }
    }
    // `plot samples`: one series per answer, its count in the legend, as the rows say.
    let svg = dir.join("s.svg");
    let (code, err) = run(&[
        "plot",
        "samples",
        out.to_str().unwrap(),
        "--x",
        "terrain_pitch_rad",
        "--y",
        "trunk_z_m",
        "--out",
        svg.to_str().unwrap(),
    ]);
    assert_eq!(code, 0, "{err}");
    let text = std::fs::read_to_string(&svg).unwrap();
    let feasible = a
        .iter()
        .filter(|r| {
            field(r, "status") == "ok"
                && field(r, "margin_m") != "null"
                && num(r, "margin_m") >= 0.0
        })
        .count();
    assert!(
        text.contains(&format!("feasible (margin ≥ 0): {feasible}")),
        "{feasible}"
    );
    if feasible < a.len() {
        assert!(text.contains(&format!(": {}", a.len() - feasible)));
    }
    // A dataset without samples is refused, naming why.
    let grid = dir.join("grid");
    let g = dir.join("g.toml");
    std::fs::write(&g, stance()).unwrap();
    assert_eq!(run_job(g.to_str().unwrap(), "1", &grid).0, 0);
    let (code, err) = run(&[
        "plot",
        "samples",
        grid.to_str().unwrap(),
        "--x",
        "payload_kg",
        "--y",
        "mu",
        "--out",
        dir.join("g.svg").to_str().unwrap(),
    ]);
    assert_eq!(code, 2, "{err}");
    assert!(err.contains("no [samples]"), "{err}");
}

/// Bad sampler settings stop the job before any work, naming the key and the fix.
#[test]
fn bad_sampler_settings_are_named() {
    let dir = tmp("badsamples");
    let good = job("cvt", 8);
    let cases: Vec<(String, &str, &str)> = vec![
        (
            good.replace("method = \"cvt\"", "method = \"lhs\""),
            "samples.method",
            "use \"uniform\", \"cvt\" or \"adaptive\"",
        ),
        (
            good.replace("\"trunk.x\" = [-0.1, 0.1]", "\"trunk.x\" = [0.1, 0.1]"),
            "samples.ranges.trunk.x",
            "low < high",
        ),
        (
            good.replace("\"trunk.x\" = [-0.1, 0.1]", "\"trunk.x\" = [0.1, -0.1]"),
            "samples.ranges.trunk.x",
            "low < high",
        ),
        (
            good.replace("\"trunk.x\" = [-0.1, 0.1]", "\"trunk.height\" = [0.1, 0.2]"),
            "samples.ranges.trunk.height",
            "unknown parameter",
        ),
        (
            good.replace(
                "\"trunk.x\" = [-0.1, 0.1]",
                "\"torque_scale.kfe\" = [0.5, 1.0]",
            ),
            "samples.ranges.torque_scale.kfe",
            "not a stance dimension",
        ),
        (
            good.replace("\"mu\" = [0.4, 0.9]", "\"mu\" = [-0.4, 0.9]"),
            "samples.ranges.mu",
            "",
        ),
        (
            good.replace("\"mu\" = [0.4, 0.9]", "\"mu\" = [nan, 0.9]"),
            "samples.ranges.mu",
            "not finite",
        ),
        (
            good.replace("payload_kg = [0.0, 20.0]", "\"trunk.x\" = [0.0, 0.1]"),
            "samples.ranges.trunk.x",
            "one home",
        ),
        (
            good.replace("n = 8", "n = 20001"),
            "samples.n",
            "give 1 to 20000",
        ),
        (good.replace("n = 8", "n = 0"), "samples.n", "give 1 to"),
        (
            good.replace("n = 8", "n = 20000\niterations = 500"),
            "samples.n",
            "lower n, iterations",
        ),
        (
            good.replace("n = 8", "n = 8\niterations = 100000"),
            "samples.iterations",
            "at most 500",
        ),
        (
            job("uniform", 8).replace("n = 8", "n = 8\niterations = 5"),
            "samples.iterations",
            "method = \"cvt\"",
        ),
        (
            format!("{}\n[samples]\nn = 4\n", stance()),
            "samples.ranges",
            "no dimension",
        ),
        (
            good.replace("n = 8", "n = 8\ncolour = 1"),
            "",
            "unknown field `colour`",
        ),
    ];
    for (i, (text, key, fix)) in cases.iter().enumerate() {
        let p = dir.join(format!("bad{i}.toml"));
        std::fs::write(&p, text).unwrap();
        let out = dir.join(format!("out{i}"));
        let (code, err) = run_job(p.to_str().unwrap(), "1", &out);
        assert_eq!(code, 2, "case {i}: {err}");
        assert!(
            err.contains(key) && err.contains(fix),
            "case {i}: expected {key:?} and {fix:?} in: {err}"
        );
        assert!(!out.exists(), "case {i}: output written");
    }
}

/// HyQ on three legs (lf, rf, lh; the right hind lifted), the right-front and left-hind feet
/// moved forward or back by `u ∈ [0, 1]²` mapped to ±0.25 m: is the whole-body CoM inside
/// its feasible region? The support triangle's diagonal rf–lh runs close to the CoM, so the
/// answer changes across the square.
fn hyq_three_legs_feasible(
    m: &legfeas::robot::RobotModel,
    ws: &mut legfeas::feasibility::RegionWorkspace,
    u: &[f64],
) -> bool {
    use legfeas::feasibility::*;
    use legfeas::robot::stance::*;
    let (a, b) = (-0.25 + 0.5 * u[0], -0.25 + 0.5 * u[1]);
    let feet = [
        (0, [0.37, 0.33, 0.0]),
        (1, [0.37 + a, -0.33, 0.0]),
        (2, [-0.37 + b, 0.33, 0.0]),
    ];
    let spec = ModelStanceSpec::flat([0.0, 0.0, 0.58], feet, 0.7);
    match build_stance(m, &spec) {
        StanceOutcome::Ready(ms) => {
            let r = compute_region(
                &ms.stance,
                RegionKind::Feasible,
                &RegionConfig::default(),
                ws,
            );
            r.status == RegionStatus::Ok
                && r.polygon
                    .signed_distance([ms.com[0], ms.com[1]])
                    .is_some_and(|d| d >= 0.0)
        }
        StanceOutcome::IkFailed { .. } => false,
    }
}

/// Adaptive refinement earns its keep (issue #19's case with a known boundary): the
/// feasible fraction of the square of two foothold offsets, estimated from a CVT of 64
/// samples and eight rounds of at most 32 refinement samples weighted by their cells'
/// volumes, is within 1 % of the truth (a 200 × 200 lattice of the same question), where
/// uniform sampling needs `p(1 − p)/e²` samples for an RMS error `e` (binomial); the adaptive
/// estimate needs at least 5× fewer samples than uniform sampling for an error as large as
/// the area its tessellation misclassifies (a bound on its error, measured on the lattice),
/// and most of the refinement samples sit in uncertain cells (within one cell of the
/// boundary).
#[test]
fn adaptive_refinement_estimates_the_feasible_fraction() {
    use legfeas::geometry::cvt::*;
    let m = legfeas::robot::shipped::shipped("hyq", &Default::default())
        .unwrap()
        .unwrap();
    let mut ws = legfeas::feasibility::RegionWorkspace::new();
    let g = 200;
    let lattice: Vec<([f64; 2], bool)> = (0..g * g)
        .map(|k| {
            let u = [
                ((k / g) as f64 + 0.5) / g as f64,
                ((k % g) as f64 + 0.5) / g as f64,
            ];
            (u, hyq_three_legs_feasible(&m, &mut ws, &u))
        })
        .collect();
    let p = lattice.iter().filter(|x| x.1).count() as f64 / (g * g) as f64;
    assert!(
        0.2 < p && p < 0.8,
        "the boundary crosses the square: p = {p}"
    );

    let mut pts = cvt(&[0.0; 2], &[1.0; 2], 64, 5, &CvtConfig::default()).points;
    let mut class: Vec<bool> = pts
        .chunks(2)
        .map(|u| hyq_three_legs_feasible(&m, &mut ws, u))
        .collect();
    let mut in_uncertain = 0usize;
    let mut added = 0usize;
    for round in 0..8 {
        let r = refine(&pts, 2, &class, 32, 40, 1000 + round);
        if r.points.is_empty() {
            break;
        }
        added += r.points.len() / 2;
        for u in r.points.chunks(2) {
            class.push(hyq_three_legs_feasible(&m, &mut ws, u));
        }
        pts.extend(&r.points);
        let rr = refine(&pts, 2, &class, 0, 1, 0);
        let n_old = pts.len() / 2 - r.points.len() / 2;
        in_uncertain += (n_old..pts.len() / 2)
            .filter(|&i| !rr.disagreeing[i].is_empty())
            .count();
    }
    let n = pts.len() / 2;
    let vol = cell_volumes(&pts, 2, 400, 77);
    let est: f64 = vol
        .iter()
        .zip(&class)
        .filter(|(_, &c)| c)
        .map(|(v, _)| v)
        .sum();
    let e = (est - p).abs();
    // A bound on the error whatever the luck of the cancellation: the share of the lattice
    // whose nearest sample answers differently (the misclassified area).
    let tree = KdTree::new(&pts, 2);
    let wrong = lattice
        .iter()
        .filter(|(u, c)| class[tree.nearest(u, None).unwrap().0] != *c)
        .count() as f64
        / (g * g) as f64;
    let n_uniform = p * (1.0 - p) / (wrong * wrong);
    eprintln!(
        "truth {p:.4}, adaptive {est:.4} from {n} samples (error {e:.4}, misclassified {wrong:.4}); uniform needs {n_uniform:.0} for an RMS error of {wrong:.4}; {in_uncertain} of {added} refinement samples in uncertain cells"
    );
    assert!(e < 0.01 * p, "estimate {est} vs truth {p}");
    assert!(5.0 * n as f64 <= n_uniform, "{n} samples vs {n_uniform:.0}");
    assert!(in_uncertain * 2 > added, "{in_uncertain} of {added}");
}

/// An adaptive job: HyQ on three legs over the right-front and left-hind foot offsets
/// (the case of `adaptive_refinement_estimates_the_feasible_fraction`), two payloads, a CVT
/// of 16 and three rounds of up to 8.
fn adaptive_job() -> String {
    let base = crate::batch::SMALL
        .replace(
            "legs = [\"lf\", \"rf\", \"lh\", \"rh\"]",
            "legs = [\"lf\", \"rf\", \"lh\"]",
        )
        .replace("\"torque_scale.kfe\" = [1.0, 0.5]\n", "");
    format!(
        "{base}\n[run]\nchunk_size = 3\n\n[samples]\nmethod = \"adaptive\"\nn = 16\nrounds = 3\nper_round = 8\nseed = 5\n\n[samples.ranges]\n\"feet.rf.dx\" = [-0.25, 0.25]\n\"feet.lh.dx\" = [-0.25, 0.25]\n"
    )
}

/// The rows of `samples.parquet`, as text with floats by their bits.
fn samples_rows(root: &std::path::Path) -> Vec<String> {
    use arrow_array::{Array, BooleanArray, Float64Array, ListArray, UInt32Array};
    let f = std::fs::File::open(root.join("samples.parquet")).unwrap();
    let mut out = Vec::new();
    let reader = parquet::arrow::arrow_reader::ParquetRecordBatchReaderBuilder::try_new(f)
        .unwrap()
        .build()
        .unwrap();
    for b in reader {
        let b = b.unwrap();
        for r in 0..b.num_rows() {
            let cells: Vec<String> = b
                .schema()
                .fields()
                .iter()
                .enumerate()
                .map(|(c, fld)| {
                    let a = b.column(c);
                    let v = if let Some(x) = a.as_any().downcast_ref::<UInt32Array>() {
                        x.value(r).to_string()
                    } else if let Some(x) = a.as_any().downcast_ref::<Float64Array>() {
                        format!("{:x}", x.value(r).to_bits())
                    } else if let Some(x) = a.as_any().downcast_ref::<BooleanArray>() {
                        x.value(r).to_string()
                    } else {
                        let l = a.as_any().downcast_ref::<ListArray>().unwrap().value(r);
                        let l = l.as_any().downcast_ref::<UInt32Array>().unwrap();
                        l.values()
                            .iter()
                            .map(|v| v.to_string())
                            .collect::<Vec<_>>()
                            .join(",")
                    };
                    format!("{}={v}", fld.name())
                })
                .collect();
            out.push(cells.join(" "));
        }
    }
    out
}

/// An adaptive job runs all its rounds in one `legfeas run`: the same rows (and the same
/// `samples.parquet`) on 1 and 2 threads, and on 3 shards run round by round (a shard whose
/// next round waits for the others stops with a note and is run again, as a chained job
/// array would). The refinement samples carry their round and the cell they refine; the
/// final cell volumes sum to the box; every uncertain sample's disagreeing neighbours
/// answer differently at some grid point.
#[test]
fn adaptive_rounds_agree_on_threads_and_shards() {
    let dir = tmp("adaptive");
    let path = dir.join("a.toml");
    std::fs::write(&path, adaptive_job()).unwrap();
    let p = path.to_str().unwrap();
    let (one, two, shards) = (dir.join("one"), dir.join("two"), dir.join("shards"));
    assert_eq!(run_job(p, "1", &one), (0, String::new()));
    assert_eq!(run_job(p, "2", &two).0, 0);
    let mut waits = 0;
    for _ in 0..4 {
        for i in 0..3 {
            let out = bin()
                .args([
                    "run",
                    p,
                    "--threads",
                    "1",
                    "--output",
                    shards.to_str().unwrap(),
                ])
                .args(["--shard-index", &i.to_string(), "--shard-count", "3"])
                .output()
                .unwrap();
            assert!(
                out.status.success(),
                "{}",
                String::from_utf8_lossy(&out.stderr)
            );
            waits += String::from_utf8_lossy(&out.stderr).contains("run this shard again") as usize;
        }
    }
    assert!(
        waits >= 2,
        "the shards waited for each other's rounds ({waits} waits)"
    );
    let a = rows(&one);
    assert!(a == rows(&two), "1 and 2 threads differ");
    assert!(a == rows(&shards), "1 and 3 shards differ");
    assert_eq!(samples_rows(&one), samples_rows(&two));
    assert_eq!(samples_rows(&one), samples_rows(&shards));

    let mut by_round = [0usize; 4];
    for r in a.iter().filter(|r| num(r, "payload_kg") == 0.0) {
        let round: usize = field(r, "sample_round").parse().unwrap();
        by_round[round] += 1;
        let id: usize = field(r, "sample_id").parse().unwrap();
        if round == 0 {
            assert!(id < 16);
            assert_eq!(field(r, "refines_sample"), "null");
        } else {
            assert!(
                (16 + (round - 1) * 8..16 + round * 8).contains(&id),
                "{id} in round {round}"
            );
            let parent: usize = field(r, "refines_sample").parse().unwrap();
            assert!(parent < 16 + (round - 1) * 8);
        }
    }
    assert_eq!(by_round[0], 16);
    assert!(by_round[1] > 0, "{by_round:?}");
    let s = samples_rows(&one);
    let total: usize = by_round.iter().sum();
    assert_eq!(s.len(), total);
    let vol: f64 = s
        .iter()
        .map(|r| f64::from_bits(u64::from_str_radix(&field(r, "cell_volume"), 16).unwrap()))
        .sum();
    assert!((vol - 0.25).abs() < 1e-12, "{vol}");
    // The answers of each sample (both payloads), from the rows.
    let mut answer = std::collections::BTreeMap::<u32, Vec<bool>>::new();
    for r in &a {
        let ok = field(r, "status") == "ok"
            && field(r, "margin_m") != "null"
            && num(r, "margin_m") >= 0.0;
        answer
            .entry(field(r, "sample_id").parse().unwrap())
            .or_default()
            .push(ok);
    }
    for r in &s {
        let id: u32 = field(r, "sample_id").parse().unwrap();
        let list = field(r, "disagreeing_neighbours");
        let ns: Vec<u32> = list
            .split(',')
            .filter(|x| !x.is_empty())
            .map(|x| x.parse().unwrap())
            .collect();
        assert_eq!(field(r, "uncertain") == "true", !ns.is_empty());
        for n in ns {
            assert_ne!(answer[&id], answer[&n], "{id} and {n}");
        }
    }
}

/// Killed with SIGKILL at pseudo-random moments and resumed, an adaptive run ends with the
/// rows and samples of an uninterrupted one: resume works within and between rounds.
#[test]
fn adaptive_kill_and_resume() {
    let dir = tmp("adaptive-kill");
    let path = dir.join("a.toml");
    std::fs::write(&path, adaptive_job()).unwrap();
    let p = path.to_str().unwrap();
    let reference = dir.join("reference");
    let t0 = std::time::Instant::now();
    assert_eq!(run_job(p, "1", &reference).0, 0);
    let span = (t0.elapsed().as_millis() as u64).max(20);
    // Kills at pseudo-random moments; a run that completes is checked, then the next one
    // starts from an empty directory, until enough kills have landed.
    let (want, want_samples) = (rows(&reference), samples_rows(&reference));
    let mut s: u64 = 0x9E37_79B9_7F4A_7C15;
    let (mut kills, mut round) = (0, 0);
    while kills < 4 && round < 20 {
        round += 1;
        let out = dir.join(format!("killed-{round}"));
        for _ in 0..12 {
            s ^= s << 13;
            s ^= s >> 7;
            s ^= s << 17;
            let mut child = bin()
                .args([
                    "run",
                    p,
                    "--threads",
                    "2",
                    "--quiet",
                    "--output",
                    out.to_str().unwrap(),
                ])
                .stdout(std::process::Stdio::null())
                .stderr(std::process::Stdio::null())
                .spawn()
                .unwrap();
            std::thread::sleep(std::time::Duration::from_millis(2 + s % span));
            if child.try_wait().unwrap().is_none() {
                child.kill().unwrap();
                kills += 1;
            }
            child.wait().unwrap();
        }
        assert_eq!(run_job(p, "2", &out).0, 0);
        assert!(want == rows(&out), "resumed rows differ (round {round})");
        assert_eq!(want_samples, samples_rows(&out));
    }
    assert!(kills >= 4, "{kills} kills landed");
}

/// The payload's position as a sampled dimension (`payload.x`, `payload.z`): its columns
/// hold the sampled values, and a row's region equals, bit for bit, `legfeas eval` of the
/// same stance with the payload there.
#[test]
fn payload_position_is_a_stance_dimension() {
    let dir = tmp("payload");
    let text = format!(
        "{}\n[samples]\nmethod = \"uniform\"\nn = 4\nseed = 8\n\n[samples.ranges]\n\"payload.x\" = [-0.2, 0.2]\n\"payload.z\" = [0.0, 0.15]\n",
        stance().replace("payload_kg = [0.0, 20.0]", "payload_kg = [30.0]")
    );
    let path = dir.join("p.toml");
    std::fs::write(&path, text).unwrap();
    let out = dir.join("out");
    let (code, err) = run_job(path.to_str().unwrap(), "1", &out);
    assert_eq!(code, 0, "{err}");
    let a = rows(&out);
    assert_eq!(a.len(), 4);
    for r in &a {
        let (x, z) = (num(r, "payload_x_m"), num(r, "payload_z_m"));
        assert!(
            (-0.2..=0.2).contains(&x) && (0.0..=0.15).contains(&z),
            "{x} {z}"
        );
    }
    let r = &a[2];
    let (x, z) = (num(r, "payload_x_m"), num(r, "payload_z_m"));
    let problem = serde_json::json!({
        "kind": "feasible", "model": "hyq",
        "trunk": {"position": [0.0, 0.0, 0.58]},
        "payload": {"mass": 30.0, "position": [x, 0.0, z]},
        "contacts": [
            {"limb": "lf", "position": [0.37, 0.33, 0.0], "mu": 0.7},
            {"limb": "rf", "position": [0.37, -0.33, 0.0], "mu": 0.7},
            {"limb": "lh", "position": [-0.37, 0.33, 0.0], "mu": 0.7},
            {"limb": "rh", "position": [-0.37, -0.33, 0.0], "mu": 0.7}
        ]
    });
    let pj = dir.join("p.json");
    std::fs::write(&pj, problem.to_string()).unwrap();
    let o = bin().args(["eval", pj.to_str().unwrap()]).output().unwrap();
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    assert_eq!(
        v["area"].as_f64().unwrap().to_bits(),
        num(r, "area_m2").to_bits()
    );
    assert_eq!(
        v["margin"].as_f64().unwrap().to_bits(),
        num(r, "margin_m").to_bits()
    );
}

/// `criterion = "margin"`: two samples disagree where their margins differ by more than the
/// tolerance. Every disagreeing pair of `samples.parquet` does, at some grid task, by the
/// rows' own margins; and refinement samples are placed (the margin changes across the
/// square even where the answer does not).
#[test]
fn adaptive_on_the_margin() {
    let dir = tmp("margin");
    let text = adaptive_job().replace(
        "seed = 5",
        "seed = 5\ncriterion = \"margin\"\ntolerance = 0.02",
    );
    let path = dir.join("m.toml");
    std::fs::write(&path, text).unwrap();
    let out = dir.join("out");
    let (code, err) = run_job(path.to_str().unwrap(), "2", &out);
    assert_eq!(code, 0, "{err}");
    let a = rows(&out);
    let mut margins = std::collections::BTreeMap::<u32, Vec<Option<f64>>>::new();
    for r in &a {
        let m = (field(r, "status") == "ok" && field(r, "margin_m") != "null")
            .then(|| num(r, "margin_m"));
        margins
            .entry(field(r, "sample_id").parse().unwrap())
            .or_default()
            .push(m);
    }
    assert!(a.iter().any(|r| field(r, "sample_round") != "0"));
    let mut pairs = 0;
    for r in samples_rows(&out) {
        let id: u32 = field(&r, "sample_id").parse().unwrap();
        for n in field(&r, "disagreeing_neighbours")
            .split(',')
            .filter(|x| !x.is_empty())
        {
            let n: u32 = n.parse().unwrap();
            let differ = margins[&id]
                .iter()
                .zip(&margins[&n])
                .any(|(x, y)| match (x, y) {
                    (Some(x), Some(y)) => (x - y).abs() > 0.02,
                    _ => x != y,
                });
            assert!(differ, "{id} and {n}: {:?} {:?}", margins[&id], margins[&n]);
            pairs += 1;
        }
    }
    assert!(pairs > 0);
}
