//! `[samples]`: the sample methods and their settings, their resolution, and the rounds of
//! adaptive samples (each planned from the answers of the rounds before it).

use super::*;

/// How `[samples]` places its samples.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum SampleMethod {
    /// Seeded uniform draws: sample `i` is a pure function of the seed and `i`, never
    /// materialised, so their number costs no memory.
    Uniform,
    /// A centroidal Voronoi tessellation of the box ([`crate::geometry::cvt`]), computed when
    /// the job is planned (the same on every shard), with each sample's cell volume.
    Cvt,
    /// A CVT first (round 0), then rounds of Voronoi refinement toward where the answer
    /// changes, each planned from the results of the rounds before ([`Adaptive`]).
    Adaptive,
}

impl SampleMethod {
    pub fn name(self) -> &'static str {
        match self {
            SampleMethod::Uniform => "uniform",
            SampleMethod::Cvt => "cvt",
            SampleMethod::Adaptive => "adaptive",
        }
    }
}

/// One sampled stance dimension: a parameter (as the axes name it) and its range, or the
/// legacy trunk offsets `x`, `y` (`param` `None`, `offset` the trunk coordinate).
#[derive(Clone, Debug, PartialEq)]
pub struct SampleDim {
    /// The key as written in the job (`trunk.x`, `feet.lf.dz`, … or `x`, `y`).
    pub key: String,
    pub param: Option<Param>,
    /// For the legacy keys: the trunk coordinate offset (0: x, 1: y).
    pub offset: Option<usize>,
    pub range: [f64; 2],
}

/// What makes two samples disagree in an adaptive job: the answer of the deciding
/// analysis's row at each grid point.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Criterion {
    /// The CoM is feasible: status `ok` and `margin_m ≥ 0`.
    Feasible,
    /// The region exists: status `ok`.
    Status,
    /// The margin changes across the cell: two samples disagree where their `margin_m`
    /// differ by more than `tolerance` (m), or only one has a region.
    Margin { tolerance: f64 },
}

impl Criterion {
    pub fn name(self) -> &'static str {
        match self {
            Criterion::Feasible => "feasible",
            Criterion::Status => "status",
            Criterion::Margin { .. } => "margin",
        }
    }
    /// The answer of one row: 1 or 0 (feasible, status), or the margin (`None` without a
    /// region).
    pub fn value(self, status: &str, margin: Option<f64>) -> Option<f64> {
        let b = |x: bool| Some(if x { 1.0 } else { 0.0 });
        match self {
            Criterion::Feasible => b(status == "ok" && margin.is_some_and(|m| m >= 0.0)),
            Criterion::Status => b(status == "ok"),
            Criterion::Margin { .. } => margin.filter(|m| status == "ok" && m.is_finite()),
        }
    }
    /// Whether two samples' answers (one per grid task) disagree at some grid task.
    pub fn disagree(self, a: &[Option<f64>], b: &[Option<f64>]) -> bool {
        a.iter().zip(b).any(|(x, y)| match (self, x, y) {
            (Criterion::Margin { tolerance }, Some(x), Some(y)) => (x - y).abs() > tolerance,
            _ => x != y,
        })
    }
}

/// The refinement rounds of [`SampleMethod::Adaptive`].
#[derive(Clone, Debug, PartialEq)]
pub struct Adaptive {
    pub rounds: usize,
    pub per_round: usize,
    pub criterion: Criterion,
    /// The analysis whose rows decide (the job's first local region analysis).
    pub analysis: &'static str,
    /// Rounds 1, 2, … once planned from the results before them.
    pub planned: Vec<RoundSamples>,
}

/// The samples of one refinement round.
#[derive(Clone, Debug, PartialEq)]
pub struct RoundSamples {
    /// In the dimensions' units, row-major.
    pub points: Vec<f64>,
    /// Each sample's cell volume in the tessellation of the samples up to this round.
    pub cell_volume: Vec<f64>,
    /// The sample whose uncertain cell each sample refines.
    pub refines: Vec<u32>,
}

/// The samples of `[samples]`: `n` points of the box spanned by the dimensions' ranges.
#[derive(Clone, Debug, PartialEq)]
pub struct Samples {
    pub n: usize,
    pub method: SampleMethod,
    pub dims: Vec<SampleDim>,
    pub seed: u64,
    /// The tessellation of [`SampleMethod::Cvt`] and of round 0 of
    /// [`SampleMethod::Adaptive`] (points and cell volumes).
    pub cvt: Option<std::sync::Arc<crate::geometry::cvt::Cvt>>,
    pub adaptive: Option<Adaptive>,
}

impl Samples {
    /// Sample `i`, one value per dimension. Uniform: the draws `d·i … d·i + d − 1` of
    /// SplitMix64 from the seed, in the dimensions' order (for the legacy `x`, `y` alone,
    /// the draws `2i`, `2i + 1` as before).
    pub fn get(&self, i: usize) -> Vec<f64> {
        if let Some((r, j)) = self.refinement_index(i) {
            let d = self.dims.len();
            return self
                .adaptive
                .as_ref()
                .expect("refinement samples are adaptive")
                .planned[r - 1]
                .points[j * d..(j + 1) * d]
                .to_vec();
        }
        match &self.cvt {
            Some(c) => c.point(i).to_vec(),
            None => {
                let d = self.dims.len();
                let mut rng = SplitMix64::skipped(self.seed, (d * i) as u64);
                self.dims
                    .iter()
                    .map(|k| rng.uniform(k.range[0], k.range[1]))
                    .collect()
            }
        }
    }
    /// The volume of sample `i`'s Voronoi cell (the units of the dimensions' product), for
    /// [`SampleMethod::Cvt`].
    pub fn cell_volume(&self, i: usize) -> Option<f64> {
        match self.refinement_index(i) {
            Some((r, j)) => self
                .adaptive
                .as_ref()
                .map(|a| a.planned[r - 1].cell_volume[j]),
            None => self.cvt.as_ref().map(|c| c.cell_volume[i]),
        }
    }
    /// The round of sample `i` (0 but for the refinement rounds of adaptive samples).
    pub fn round(&self, i: usize) -> u32 {
        self.refinement_index(i).map_or(0, |(r, _)| r as u32)
    }
    /// The sample whose uncertain cell sample `i` refines (refinement samples).
    pub(crate) fn refines(&self, i: usize) -> Option<u32> {
        let (r, j) = self.refinement_index(i)?;
        self.adaptive.as_ref().map(|a| a.planned[r - 1].refines[j])
    }
    /// Round (≥ 1) and index within it of a refinement sample.
    pub(super) fn refinement_index(&self, i: usize) -> Option<(usize, usize)> {
        let a = self.adaptive.as_ref()?;
        (i >= self.n).then(|| (1 + (i - self.n) / a.per_round, (i - self.n) % a.per_round))
    }
    /// The samples a round can hold (round 0: `n`; a refinement round: `per_round`).
    pub(crate) fn round_capacity(&self, r: usize) -> usize {
        match (&self.adaptive, r) {
            (_, 0) | (None, _) => self.n,
            (Some(a), _) => a.per_round,
        }
    }
    /// The samples round `r` holds once planned (`None`: not planned yet).
    pub(crate) fn round_len(&self, r: usize) -> Option<usize> {
        match (&self.adaptive, r) {
            (_, 0) | (None, _) => Some(self.n),
            (Some(a), _) => a
                .planned
                .get(r - 1)
                .map(|p| p.points.len() / self.dims.len()),
        }
    }
    /// The volume of the box of the sampled dimensions.
    pub fn box_volume(&self) -> f64 {
        self.dims.iter().map(|k| k.range[1] - k.range[0]).product()
    }
    /// Samples `ids` in the box scaled to the unit cube, row-major.
    pub(crate) fn unit_points(&self, ids: &[usize]) -> Vec<f64> {
        ids.iter()
            .flat_map(|&i| {
                self.get(i)
                    .into_iter()
                    .zip(&self.dims)
                    .map(|(x, k)| (x - k.range[0]) / (k.range[1] - k.range[0]))
            })
            .collect()
    }
    /// Points of the unit cube (row-major) in the box's units.
    pub(crate) fn box_points(&self, unit: &[f64]) -> Vec<f64> {
        unit.chunks(self.dims.len())
            .flat_map(|p| {
                p.iter()
                    .zip(&self.dims)
                    .map(|(u, k)| k.range[0] + u * (k.range[1] - k.range[0]))
            })
            .collect()
    }
    /// The ids of the samples of rounds `0..rounds` that exist (a round may hold fewer
    /// than its capacity; an unplanned one holds none).
    pub fn ids(&self, rounds: usize) -> Vec<usize> {
        (0..rounds)
            .flat_map(|q| {
                let base = self.round_base(q);
                base..base + self.round_len(q).unwrap_or(0)
            })
            .collect()
    }
    /// The id of round `r`'s first sample.
    pub fn round_base(&self, r: usize) -> usize {
        match (&self.adaptive, r) {
            (_, 0) | (None, _) => 0,
            (Some(a), _) => self.n + (r - 1) * a.per_round,
        }
    }
}

/// The samples of `[samples]`, checked: the method, the count within the method's bound,
/// each dimension a numeric stance parameter (as the axes name them; not also an axis or
/// point parameter) with a finite range of positive width inside the parameter's bounds.
/// A CVT is computed here (at plan time, the same on every shard); uniform samples are
/// computed when a task needs one.
pub(super) fn samples_of(
    file: &str,
    samples: Option<&crate::job::spec::SamplesSpec>,
    seed: u64,
    grid_params: &[Param],
    param: &dyn Fn(&str, &str) -> Result<Param, JobError>,
    value: &dyn Fn(&str, &Param, &toml::Value) -> Result<Value, JobError>,
) -> Result<Option<Samples>, JobError> {
    let Some(s) = samples else {
        return Ok(None);
    };
    let method = match s.method.as_deref() {
        None | Some("uniform") => SampleMethod::Uniform,
        Some("cvt") => SampleMethod::Cvt,
        Some("adaptive") => SampleMethod::Adaptive,
        Some(other) => {
            let other: String = other.chars().take(40).collect();
            return Err(err(
                file,
                "samples.method",
                format!("unknown method \"{other}\": use \"uniform\", \"cvt\" or \"adaptive\""),
            ));
        }
    };
    let max = match method {
        SampleMethod::Uniform => bounds::MAX_JOB_SAMPLES,
        SampleMethod::Cvt | SampleMethod::Adaptive => bounds::MAX_CVT_SAMPLES,
    };
    if !(1..=max).contains(&s.n) {
        return Err(err(
            file,
            "samples.n",
            format!(
                "{}: give 1 to {max} samples (method \"{}\")",
                s.n,
                method.name()
            ),
        ));
    }
    let mut dims = Vec::new();
    for (k, r, i) in [("x", s.x, 0), ("y", s.y, 1)] {
        if let Some(r) = r {
            check(file, &format!("samples.{k}"), &r, &bounds::POSITION)?;
            if r[0] > r[1] {
                return Err(err(
                    file,
                    &format!("samples.{k}"),
                    "a [low, high] range of trunk offsets (m) with low ≤ high",
                ));
            }
            dims.push(SampleDim {
                key: k.into(),
                param: None,
                offset: Some(i),
                range: r,
            });
        }
    }
    let ranges = s.ranges.as_ref().map_or(&[][..], |r| r.as_slice());
    if ranges.len() + dims.len() > crate::geometry::cvt::MAX_DIMENSIONS {
        return Err(err(
            file,
            "samples.ranges",
            format!(
                "{} dimensions: give at most {}",
                ranges.len() + dims.len(),
                crate::geometry::cvt::MAX_DIMENSIONS
            ),
        ));
    }
    for (key, r) in ranges {
        let at = format!(
            "samples.ranges.{}",
            key.chars().take(60).collect::<String>()
        );
        let p = param(&at, key)?;
        let numeric = matches!(
            p,
            Param::Trunk(_)
                | Param::Terrain(_)
                | Param::FeetOffset(_)
                | Param::FootOffset(..)
                | Param::Mu
                | Param::PayloadKg
                | Param::PayloadPosition(_)
        );
        if !numeric {
            return Err(err(file, &at, "not a stance dimension: sample trunk.x/y/z/roll/pitch/yaw, feet.dx/dy/dz, feet.<limb>.dx/dy/dz, terrain.roll/pitch, mu, payload_kg or payload.x/y/z"));
        }
        if grid_params.contains(&p) || dims.iter().any(|d| d.param.as_ref() == Some(&p)) {
            return Err(err(
                file,
                &at,
                "this parameter is also set by the axes, the points or another key: give it one home",
            ));
        }
        for x in r {
            value(&at, &p, &toml::Value::Float(*x))?;
        }
        // Both ends are finite (checked above).
        if r[0] >= r[1] {
            return Err(err(
                file,
                &at,
                format!("[{}, {}]: a [low, high] range with low < high", r[0], r[1]),
            ));
        }
        dims.push(SampleDim {
            key: key.clone(),
            param: Some(p),
            offset: None,
            range: *r,
        });
    }
    if dims.is_empty() {
        return Err(err(
            file,
            "samples.ranges",
            "no dimension to sample: give ranges, e.g. \"trunk.x\" = [-0.1, 0.1]",
        ));
    }
    let iterations = s
        .iterations
        .unwrap_or(crate::geometry::cvt::CvtConfig::default().iterations);
    if iterations > bounds::MAX_CVT_ITERATIONS {
        return Err(err(
            file,
            "samples.iterations",
            format!(
                "{iterations}: give at most {} Lloyd iterations",
                bounds::MAX_CVT_ITERATIONS
            ),
        ));
    }
    if s.iterations.is_some() && method == SampleMethod::Uniform {
        return Err(err(
            file,
            "samples.iterations",
            "Lloyd iterations are a setting of method = \"cvt\" or \"adaptive\": remove it or set the method",
        ));
    }
    let adaptive = adaptive_of(file, s, method)?;
    if method != SampleMethod::Uniform {
        // The tessellation's cost, planned again by every shard: (samples) × (probe rounds)
        // × (a nearest-neighbour query's cost, which a k-d tree keeps near 2^d until that
        // exceeds the samples), in units of `bounds::CVT_SECONDS_PER_WORK`.
        let (rounds, per_round) = adaptive
            .as_ref()
            .map_or((0, 0), |a| (a.rounds, a.per_round));
        let total = (s.n + rounds * per_round) as f64;
        let work =
            total * (iterations + 5 + 6 * rounds) as f64 * total.min(2f64.powi(dims.len() as i32));
        if work > bounds::MAX_CVT_WORK {
            return Err(err(
                file,
                "samples.n",
                format!(
                    "{} samples in {} dimensions with {iterations} Lloyd iterations{}: about {:.0} s of planning on one core, more than the bound of {:.0} s; lower n, iterations or the number of dimensions",
                    total,
                    dims.len(),
                    if rounds > 0 { format!(" and {rounds} rounds") } else { String::new() },
                    work * bounds::CVT_SECONDS_PER_WORK,
                    bounds::MAX_CVT_WORK * bounds::CVT_SECONDS_PER_WORK
                ),
            ));
        }
    }
    let seed = s.seed.unwrap_or(seed);
    let cvt = match method {
        SampleMethod::Uniform => None,
        SampleMethod::Cvt | SampleMethod::Adaptive => {
            let lo: Vec<f64> = dims.iter().map(|d| d.range[0]).collect();
            let hi: Vec<f64> = dims.iter().map(|d| d.range[1]).collect();
            if let Some(d) = dims.iter().find(|d| d.range[0] >= d.range[1]) {
                return Err(err(
                    file,
                    &format!("samples.{}", d.key),
                    "a CVT needs a range of positive width: low < high",
                ));
            }
            let cfg = crate::geometry::cvt::CvtConfig {
                iterations,
                ..Default::default()
            };
            Some(std::sync::Arc::new(crate::geometry::cvt::cvt(
                &lo, &hi, s.n, seed, &cfg,
            )))
        }
    };
    Ok(Some(Samples {
        n: s.n,
        method,
        dims,
        seed,
        cvt,
        adaptive,
    }))
}

/// The rounds of `method = "adaptive"` (the deciding analysis is set once the analyses are
/// known); their keys under another method are an error.
pub(super) fn adaptive_of(
    file: &str,
    s: &crate::job::spec::SamplesSpec,
    method: SampleMethod,
) -> Result<Option<Adaptive>, JobError> {
    if method != SampleMethod::Adaptive {
        for (k, set) in [
            ("rounds", s.rounds.is_some()),
            ("per_round", s.per_round.is_some()),
            ("criterion", s.criterion.is_some()),
            ("tolerance", s.tolerance.is_some()),
        ] {
            if set {
                return Err(err(
                    file,
                    &format!("samples.{k}"),
                    "a setting of method = \"adaptive\": remove it or set the method",
                ));
            }
        }
        return Ok(None);
    }
    let rounds = s.rounds.ok_or_else(|| {
        err(
            file,
            "samples.rounds",
            "missing: give the refinement rounds after the first CVT, e.g. rounds = 4",
        )
    })?;
    if !(1..=bounds::MAX_SAMPLE_ROUNDS).contains(&rounds) {
        return Err(err(
            file,
            "samples.rounds",
            format!("{rounds}: give 1 to {} rounds", bounds::MAX_SAMPLE_ROUNDS),
        ));
    }
    let per_round = s.per_round.ok_or_else(|| {
        err(
            file,
            "samples.per_round",
            "missing: give the most samples a round adds, e.g. per_round = 32",
        )
    })?;
    if !(1..=bounds::MAX_CVT_SAMPLES).contains(&per_round)
        || s.n + rounds * per_round > bounds::MAX_CVT_SAMPLES
    {
        return Err(err(
            file,
            "samples.per_round",
            format!(
                "{per_round}: n + rounds × per_round must be 1 to {} samples",
                bounds::MAX_CVT_SAMPLES
            ),
        ));
    }
    let criterion = match s.criterion.as_deref() {
        None | Some("feasible") => Criterion::Feasible,
        Some("status") => Criterion::Status,
        Some("margin") => {
            let tolerance = s.tolerance.unwrap_or(0.01);
            check(
                file,
                "samples.tolerance",
                &[tolerance],
                &bounds::MARGIN_TOLERANCE,
            )?;
            Criterion::Margin { tolerance }
        }
        Some(other) => {
            let other: String = other.chars().take(40).collect();
            return Err(err(
                file,
                "samples.criterion",
                format!("unknown criterion \"{other}\": use \"feasible\" (status ok and the CoM inside, margin ≥ 0), \"status\" (status ok) or \"margin\" (margins differing by more than tolerance)"),
            ));
        }
    };
    if s.tolerance.is_some() && !matches!(criterion, Criterion::Margin { .. }) {
        return Err(err(
            file,
            "samples.tolerance",
            "a setting of criterion = \"margin\": remove it or set the criterion",
        ));
    }
    Ok(Some(Adaptive {
        rounds,
        per_round,
        criterion,
        analysis: "",
        planned: Vec::new(),
    }))
}

/// First task id of each round of an adaptive job (`rounds + 2` entries, the last the task
/// count): round `r` holds `capacity(r) × grid` task ids and starts on a chunk boundary, so
/// that no chunk mixes rounds (a round is planned from the results of those before it).
pub(super) fn round_starts(s: &Samples, grid: u64, chunk_size: u64) -> Vec<u64> {
    let rounds = s.adaptive.as_ref().map_or(0, |a| a.rounds);
    let mut out = vec![0u64];
    for r in 0..=rounds {
        let end = out[r].saturating_add((s.round_capacity(r) as u64).saturating_mul(grid));
        out.push(end.div_ceil(chunk_size).saturating_mul(chunk_size));
    }
    out
}

impl Plan {
    /// Tasks per sample (grid points × axes).
    pub(crate) fn grid_tasks(&self) -> u64 {
        self.axes
            .iter()
            .fold(self.points.len() as u64, |n, a| n * a.values.len() as u64)
    }
    /// Adaptive samples: the chunks of round `r`.
    pub(crate) fn round_chunks(&self, r: usize) -> std::ops::Range<u64> {
        let cs = self.chunk_size as u64;
        (self.round_start[r] / cs)..(self.round_start[r + 1] / cs)
    }
    /// The number of rounds (1 but for adaptive samples).
    pub(crate) fn n_rounds(&self) -> usize {
        self.round_start.len().saturating_sub(1).max(1)
    }
    /// Adaptive samples: the round of task `t` and its index within the round.
    pub(crate) fn round_of(&self, t: u64) -> Option<(usize, u64)> {
        if self.round_start.is_empty() {
            return None;
        }
        let r = self
            .round_start
            .partition_point(|&s| s <= t)
            .saturating_sub(1);
        Some((r, t - self.round_start[r]))
    }
    /// Whether task id `t` is a task: adaptive rounds hold up to their capacity (a round that
    /// found fewer uncertain cells, or one not planned yet, leaves ids unused, as does the
    /// padding to a chunk boundary).
    pub fn has_task(&self, t: u64) -> bool {
        match (self.round_of(t), &self.samples) {
            (Some((r, local)), Some(s)) => s
                .round_len(r)
                .is_some_and(|len| local < len as u64 * self.grid_tasks()),
            _ => t < self.n_tasks,
        }
    }
    /// Adaptive samples: plans round `r ≥ 1` from the answers of the rounds before it.
    /// `answers[i]` holds sample `i`'s answer at each grid task ([`Criterion::value`]),
    /// for every sample id below [`Samples::round_base`]`(r)`. The new samples refine the
    /// uncertain cells ([`crate::geometry::cvt::refine`]) of the samples so far, in the
    /// box normalised to the unit cube; a pure function of the plan and the answers, so every
    /// shard plans the same round.
    pub fn plan_round(&self, r: usize, answers: &[Vec<Option<f64>>]) -> RoundSamples {
        use crate::geometry::cvt::{cell_volumes, refine_by, KdTree};
        let s = self.samples.as_ref().expect("adaptive samples");
        let a = s.adaptive.as_ref().expect("adaptive samples");
        let d = s.dims.len();
        let ids = s.ids(r);
        let unit = s.unit_points(&ids);
        let seed = s.seed ^ (r as u64).wrapping_mul(0xA24B_AED4_963E_E407);
        let disagree =
            |i: usize, j: usize| a.criterion.disagree(&answers[ids[i]], &answers[ids[j]]);
        let refinement = refine_by(&unit, d, &disagree, a.per_round, 40, seed);
        let tree = KdTree::new(&unit, d);
        let refines = refinement
            .points
            .chunks(d)
            .map(|p| ids[tree.nearest(p, None).expect("samples exist").0] as u32)
            .collect();
        let mut all = unit;
        all.extend(&refinement.points);
        let volume = s.box_volume();
        let vols = cell_volumes(&all, d, 200, seed ^ 0x0C0F_FEE0);
        RoundSamples {
            points: s.box_points(&refinement.points),
            cell_volume: vols[ids.len()..].iter().map(|v| v * volume).collect(),
            refines,
        }
    }
}
