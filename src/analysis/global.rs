//! Layer 6 (analysis) — global regions and volumes (§5-3-3, §5-3-4): the region they are
//! of, the method and its settings, the heights of a volume, and the bound on the work they
//! imply; validated once, for `eval` problems and job analyses alike.

use super::local::LocalSettings;
use super::registry::{fields_of, typed, Kind};
use super::{check, Analysis, InputError, Row, ToleranceSpec};
use crate::bounds::{self, echo};
use crate::feasibility::{RegionConfig, RegionKind, RegionWorkspace};

use crate::global::{global_region, volume, GlobalMethod, GlobalRegion, SipConfig, SipStatus};
use crate::robot::stance::ModelStanceSpec;
use crate::robot::RobotModel;
use serde::Deserialize;

/// Trunk heights of a volume: a list, or a range `{from, to, step}` (both ends included).
#[derive(Clone, Debug)]
pub enum HeightsSpec {
    List(Vec<f64>),
    Range { from: f64, to: f64, step: f64 },
}

const HEIGHTS_FORM: &str = "a list of trunk heights (m), e.g. [0.5, 0.55], or a range { from = 0.5, to = 0.6, step = 0.05 }";

/// By hand rather than `untagged`, so that a wrong value says what `heights` must be (and a
/// NaN inside the list reaches the range check under its own index).
impl<'de> Deserialize<'de> for HeightsSpec {
    fn deserialize<D: serde::Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        struct V;
        impl<'de> serde::de::Visitor<'de> for V {
            type Value = HeightsSpec;
            fn expecting(&self, f: &mut std::fmt::Formatter) -> std::fmt::Result {
                f.write_str(HEIGHTS_FORM)
            }
            fn visit_seq<A: serde::de::SeqAccess<'de>>(
                self,
                mut a: A,
            ) -> Result<HeightsSpec, A::Error> {
                let mut v = Vec::new();
                while let Some(x) = a.next_element::<f64>()? {
                    if v.len() >= bounds::MAX_HEIGHTS {
                        return Err(serde::de::Error::custom(format!(
                            "more than {} heights",
                            bounds::MAX_HEIGHTS
                        )));
                    }
                    v.push(x);
                }
                Ok(HeightsSpec::List(v))
            }
            fn visit_map<A: serde::de::MapAccess<'de>>(
                self,
                mut a: A,
            ) -> Result<HeightsSpec, A::Error> {
                let (mut from, mut to, mut step) = (None, None, None);
                while let Some(k) = a.next_key::<String>()? {
                    let slot = match k.as_str() {
                        "from" => &mut from,
                        "to" => &mut to,
                        "step" => &mut step,
                        other => {
                            return Err(serde::de::Error::custom(format!(
                                "unknown key \"{}\" of a heights range; use from, to and step",
                                echo(other)
                            )))
                        }
                    };
                    *slot = Some(
                        a.next_value::<f64>()
                            .map_err(|e| serde::de::Error::custom(format!("heights.{k}: {e}")))?,
                    );
                }
                match (from, to, step) {
                    (Some(from), Some(to), Some(step)) => Ok(HeightsSpec::Range { from, to, step }),
                    _ => Err(serde::de::Error::custom(
                        "a heights range needs from, to and step (m)",
                    )),
                }
            }
        }
        d.deserialize_any(V)
    }
}

/// The heights of a volume, validated: finite, at least one, at most `MAX_HEIGHTS`.
pub fn heights_of(h: &HeightsSpec) -> Result<Vec<f64>, InputError> {
    let v = match h {
        HeightsSpec::List(v) => v.clone(),
        HeightsSpec::Range { from, to, step } => {
            check("heights.from", &[*from], &bounds::POSITION)?;
            check("heights.to", &[*to], &bounds::POSITION)?;
            if !(step.is_finite() && *step > 0.0 && *step <= bounds::POSITION.hi) {
                return Err(InputError::new(
                    "heights.step",
                    format!(
                        "{}: give a positive step (m), at most {}",
                        bounds::show(*step),
                        bounds::POSITION.hi
                    ),
                ));
            }
            if to < from {
                return Err(InputError::new(
                    "heights",
                    format!("from {from} is above to {to}; give from <= to"),
                ));
            }
            let n = (to - from) / step + 1e-9;
            if n >= bounds::MAX_HEIGHTS as f64 {
                return Err(InputError::new(
                    "heights",
                    format!(
                        "{:.0} heights; at most {} (use a larger step)",
                        n.floor() + 1.0,
                        bounds::MAX_HEIGHTS
                    ),
                ));
            }
            let n = n.floor() as usize + 1;
            // Rounded to 1e-12 m so that 0.45 + 3 × 0.05 reads 0.6.
            (0..n)
                .map(|i| ((from + i as f64 * step) * 1e12).round() / 1e12)
                .collect()
        }
    };
    if v.is_empty() || v.len() > bounds::MAX_HEIGHTS {
        return Err(InputError::new(
            "heights",
            format!("give 1 to {} trunk heights (m)", bounds::MAX_HEIGHTS),
        ));
    }
    check("heights", &v, &bounds::POSITION)?;
    Ok(v)
}

/// The default fraction of Voronoi samples placed in the boundary cells.
pub const DEFAULT_REFINE: f64 = 0.5;

/// The settings of a global region (`volume` false) or a volume, as written in a problem or
/// a job: the region, the method and its settings (`None`: no method given) and the heights.
/// Validated into the region's kind, the method and the heights (empty for a global region),
/// with the work they imply bounded.
pub fn resolve_global_settings(
    s: &GlobalSettings,
    volume: bool,
) -> Result<(RegionKind, GlobalMethod, Vec<f64>), InputError> {
    let kind = global_kind(s.region.as_deref())?;
    let Some(method) = s.method.as_deref() else {
        return Err(InputError::new(
            "method",
            "missing; give \"sip\", \"grid\", \"voronoi\" or \"trace\"",
        ));
    };
    let method = resolve_method(method, s)?;
    let heights = match (s.heights.as_ref(), volume) {
        (Some(h), true) => heights_of(h)?,
        (None, true) => {
            return Err(InputError::new(
                "heights",
                "a volume needs \"heights\": a list of trunk heights (m) or {from, to, step}",
            ))
        }
        (Some(_), false) => {
            return Err(InputError::new(
                "heights",
                "\"heights\" belongs to kind \"volume\"; a global region is computed at one trunk height",
            ))
        }
        (None, false) => Vec::new(),
    };
    check_global_work(&method, heights.len())?;
    Ok((kind, method, heights))
}

/// The region of a global region: `"feasible"` (default) or `"actuation"`.
pub fn global_kind(region: Option<&str>) -> Result<RegionKind, InputError> {
    match region {
        None | Some("feasible") => Ok(RegionKind::Feasible),
        Some("actuation") => Ok(RegionKind::Actuation),
        Some(other) => Err(InputError::new(
            "region",
            format!(
                "unknown region \"{}\"; use \"feasible\" or \"actuation\"",
                echo(other)
            ),
        )),
    }
}

/// Bounds the work of a global region (`heights` = 1) or a volume before it starts: SIP at its
/// caps, the Voronoi samples (grid and trace lattices are bounded per slice and in total as
/// they run).
pub fn check_global_work(method: &GlobalMethod, heights: usize) -> Result<(), InputError> {
    let h = heights.max(1) as f64;
    match method {
        GlobalMethod::Sip(c) => {
            let w = c.max_directions as f64 * c.max_iterations as f64 * h;
            if w > bounds::MAX_SIP_WORK {
                return Err(InputError::new(
                    "max_directions",
                    format!(
                        "{} max_directions × {} max_iterations × {heights} height(s) = {w:.0} SIP steps at most; the bound is {:.0}: give fewer directions, iterations or heights",
                        c.max_directions,
                        c.max_iterations,
                        bounds::MAX_SIP_WORK
                    ),
                ));
            }
        }
        GlobalMethod::Voronoi { samples, .. } => {
            let w = *samples as f64 * h;
            if w > bounds::MAX_GLOBAL_SAMPLES {
                return Err(InputError::new(
                    "samples",
                    format!(
                        "{samples} samples × {heights} height(s) = {w:.0} local configurations; the bound is {:.0}: give fewer samples or heights",
                        bounds::MAX_GLOBAL_SAMPLES
                    ),
                ));
            }
        }
        GlobalMethod::Grid { .. } | GlobalMethod::Trace { .. } => {}
    }
    Ok(())
}

/// Validates a method and its settings (those of `m`); a setting of another method is an
/// error.
pub fn resolve_method(method: &str, m: &GlobalSettings) -> Result<GlobalMethod, InputError> {
    // The keys of every method, as given; each method accepts its own.
    let given = [
        ("directions", m.directions.is_some()),
        ("alpha", m.alpha.is_some()),
        ("epsilon", m.epsilon.is_some()),
        ("max_iterations", m.max_iterations.is_some()),
        ("area_rel", m.area_rel.is_some()),
        ("max_directions", m.max_directions.is_some()),
        ("resolution", m.resolution.is_some()),
        ("samples", m.samples.is_some()),
        ("seed", m.seed.is_some()),
        ("refine", m.refine.is_some()),
    ];
    let only = |own: &[&str]| -> Result<(), InputError> {
        match given.iter().find(|(k, g)| *g && !own.contains(k)) {
            Some((key, _)) => Err(InputError::new(
                *key,
                format!("\"{key}\" is not a setting of method \"{}\"", echo(method)),
            )),
            None => Ok(()),
        }
    };
    Ok(match method {
        "sip" => {
            only(&[
                "directions",
                "alpha",
                "epsilon",
                "max_iterations",
                "area_rel",
                "max_directions",
            ])?;
            let d = SipConfig::default();
            let directions = m.directions.unwrap_or(d.directions);
            if !(3..=bounds::MAX_DIRECTIONS).contains(&directions) {
                return Err(InputError::new(
                    "directions",
                    format!(
                        "{directions}: give 3 to {} directions",
                        bounds::MAX_DIRECTIONS
                    ),
                ));
            }
            let alpha = m.alpha.unwrap_or(d.alpha);
            if !(alpha.is_finite() && alpha > 0.0 && alpha <= 1.0) {
                return Err(InputError::new("alpha", "the gain must be in (0, 1]"));
            }
            let epsilon = epsilon_of(m.epsilon.unwrap_or(d.epsilon))?;
            let max_iterations = m.max_iterations.unwrap_or(d.max_iterations);
            if !(1..=bounds::MAX_SIP_ITERATIONS).contains(&max_iterations) {
                return Err(InputError::new(
                    "max_iterations",
                    format!("{max_iterations}: give 1 to {}", bounds::MAX_SIP_ITERATIONS),
                ));
            }
            let area_rel = m.area_rel.unwrap_or(d.area_rel);
            if !(area_rel.is_finite() && (0.0..=1.0).contains(&area_rel)) {
                return Err(InputError::new(
                    "area_rel",
                    format!(
                        "{}: the tolerance on the bounds' gap is a fraction of the area in [0, 1]",
                        bounds::show(area_rel)
                    ),
                ));
            }
            let max_directions = m.max_directions.unwrap_or(d.max_directions.max(directions));
            if !(directions..=bounds::MAX_DIRECTIONS).contains(&max_directions) {
                return Err(InputError::new(
                    "max_directions",
                    format!(
                        "{max_directions}: give {directions} (the initial directions, no refinement) to {}",
                        bounds::MAX_DIRECTIONS
                    ),
                ));
            }
            GlobalMethod::Sip(SipConfig {
                directions,
                alpha,
                epsilon,
                max_iterations,
                area_rel,
                max_directions,
            })
        }
        "grid" => {
            only(&["resolution"])?;
            GlobalMethod::Grid {
                resolution: resolution_of(m.resolution.unwrap_or(0.01))?,
            }
        }
        "trace" => {
            only(&["resolution", "epsilon"])?;
            let resolution = resolution_of(m.resolution.unwrap_or(DEFAULT_TRACE_RESOLUTION))?;
            let epsilon = epsilon_of(m.epsilon.unwrap_or(SipConfig::default().epsilon))?;
            if epsilon >= resolution {
                return Err(InputError::new(
                    "epsilon",
                    format!(
                        "{}: the crossing tolerance must be below the resolution ({} m)",
                        bounds::show(epsilon),
                        bounds::show(resolution)
                    ),
                ));
            }
            GlobalMethod::Trace {
                resolution,
                epsilon,
            }
        }
        "voronoi" => {
            only(&["samples", "seed", "refine"])?;
            let samples = m.samples.unwrap_or(200);
            if !(1..=bounds::MAX_SAMPLES).contains(&samples) {
                return Err(InputError::new(
                    "samples",
                    format!("{samples}: give 1 to {} samples", bounds::MAX_SAMPLES),
                ));
            }
            let refine = m.refine.unwrap_or(DEFAULT_REFINE);
            if !(refine.is_finite() && (0.0..=0.9).contains(&refine)) {
                return Err(InputError::new(
                    "refine",
                    "the fraction of samples placed at the boundary must be in [0, 0.9]",
                ));
            }
            GlobalMethod::Voronoi {
                samples,
                seed: m.seed.unwrap_or(0),
                refine,
            }
        }
        other => {
            return Err(InputError::new(
                "method",
                format!(
                    "unknown method \"{}\"; use \"sip\", \"grid\", \"voronoi\" or \"trace\"",
                    echo(other)
                ),
            ))
        }
    })
}

/// The default lattice spacing (m) of method `trace`.
pub(crate) const DEFAULT_TRACE_RESOLUTION: f64 = 0.005;

/// A lattice spacing (`resolution`, m) of grid or trace.
fn resolution_of(resolution: f64) -> Result<f64, InputError> {
    if !(resolution.is_finite() && (1e-4..=10.0).contains(&resolution)) {
        return Err(InputError::new(
            "resolution",
            format!(
                "{}: the lattice spacing is in [1e-4, 10] m (the lattice itself has at most {} points)",
                bounds::show(resolution),
                bounds::MAX_SAMPLES
            ),
        ));
    }
    Ok(resolution)
}

/// A bracket tolerance (`epsilon`, m) of SIP or trace.
fn epsilon_of(epsilon: f64) -> Result<f64, InputError> {
    if !(epsilon.is_finite() && (1e-9..=1.0).contains(&epsilon)) {
        return Err(InputError::new(
            "epsilon",
            format!(
                "{}: the tolerance is a distance in [1e-9, 1] m",
                bounds::show(epsilon)
            ),
        ));
    }
    Ok(epsilon)
}

/// A method and its settings in words, with units (`legfeas plan`).
pub(crate) fn describe_method(m: &GlobalMethod) -> String {
    match m {
        GlobalMethod::Sip(c) => format!(
            "sip: {} directions refined to area_rel {} (at most {}), alpha {}, epsilon {} m, at most {} iterations each",
            c.directions,
            c.area_rel,
            c.max_directions,
            c.alpha,
            bounds::show(c.epsilon),
            c.max_iterations
        ),
        GlobalMethod::Grid { resolution } => format!("grid: resolution {resolution} m"),
        GlobalMethod::Voronoi {
            samples,
            seed,
            refine,
        } => format!("voronoi: {samples} samples, seed {seed}, refine {refine}"),
        GlobalMethod::Trace {
            resolution,
            epsilon,
        } => format!(
            "trace: resolution {resolution} m, crossings to epsilon {} m",
            bounds::show(*epsilon)
        ),
    }
}

/// What a global region says of itself in the `detail` column.
fn detail(g: &GlobalRegion) -> String {
    match g.method {
        GlobalMethod::Sip(_) => {
            let ok = g
                .directions
                .iter()
                .filter(|d| d.status == SipStatus::Converged)
                .count();
            format!("sip: {ok} of {} directions converged", g.directions.len())
        }
        _ => format!(
            "{}: {} of {} samples feasible",
            g.method.name(),
            g.counts.feasible,
            g.counts.total
        ),
    }
}

/// The row of the global region of `kind` with `spec` as the default configuration; `com`
/// is that configuration's CoM and mass when it could be built (its margin is reported).
pub(crate) fn region_row(
    model: &RobotModel,
    spec: &ModelStanceSpec,
    (kind, config, method): (RegionKind, &RegionConfig, &GlobalMethod),
    com: Option<([f64; 3], f64)>,
    ws: &mut RegionWorkspace,
) -> Row {
    let r = global_region(model, spec, kind, config, method, ws);
    let d = detail(&r);
    global_row(r.status.name(), d, r, com, config.backend)
}

/// The row of a global region: the region itself (vertices, area, centroid, the CoM's
/// margin), the hull's area and Chebyshev disc, and the bounds.
fn global_row(
    status: &str,
    detail: String,
    r: GlobalRegion,
    com: Option<([f64; 3], f64)>,
    backend: crate::lp::Backend,
) -> Row {
    let mut row = Row::of_polygon(status, detail, r.hull, r.solves, com, backend);
    if let Some((c, _)) = com {
        row.margin = r.region.signed_distance([c[0], c[1]]);
    }
    let has = !r.region.is_empty();
    row.area = has.then_some(r.area);
    row.centroid = r.region.centroid();
    row.hull_area = has.then_some(r.hull_area);
    row.area_inner = has.then_some(r.bounds.area_inner);
    row.area_outer = has.then_some(r.bounds.area_outer);
    row.vertices = r.region.into_vertices();
    row.inner_vertices = r.bounds.inner.into_vertices();
    row.outer_vertices = r.bounds.outer.into_vertices();
    row
}

/// The rows of the volume over `heights` (one per height, which replaces the trunk z).
pub(crate) fn volume_rows(
    model: &RobotModel,
    spec: &ModelStanceSpec,
    (kind, config, method): (RegionKind, &RegionConfig, &GlobalMethod),
    heights: &[f64],
    ws: &mut RegionWorkspace,
) -> Vec<Row> {
    let v = volume(model, spec, kind, config, method, heights, ws);
    v.slices
        .into_iter()
        .map(|s| {
            let d = match s.singular_ratio {
                Some(r) => format!("{}; singular_ratio {r:.3e}", detail(&s.region)),
                None => "the default pose is out of reach at this height".into(),
            };
            let mut row = global_row(s.status.name(), d, s.region, None, config.backend);
            row.height = Some(s.height);
            row.volume = Some(v.volume);
            row.volume_inner = Some(v.volume_inner);
            row.volume_outer = Some(v.volume_outer);
            row.hull_volume = Some(v.hull_volume);
            row
        })
        .collect()
}

/// The settings of a global region or a volume, as written in a problem or a job: the region
/// it is of, the method and its settings, a volume's trunk heights, and the projection of
/// each local region it evaluates.
#[derive(Clone, Debug, Default, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct GlobalSettings {
    /// `"feasible"` (default) or `"actuation"`.
    pub region: Option<String>,
    pub method: Option<String>,
    pub directions: Option<usize>,
    pub alpha: Option<f64>,
    pub epsilon: Option<f64>,
    pub max_iterations: Option<usize>,
    pub area_rel: Option<f64>,
    pub max_directions: Option<usize>,
    pub resolution: Option<f64>,
    pub samples: Option<usize>,
    pub seed: Option<u64>,
    pub refine: Option<f64>,
    pub heights: Option<HeightsSpec>,
    pub tolerance: Option<ToleranceSpec>,
    pub solver: Option<String>,
}

impl GlobalSettings {
    /// The analysis of the settings: a global region, or a volume (`volume`).
    pub fn resolve(&self, volume: bool) -> Result<Analysis, InputError> {
        let (kind, method, heights) = resolve_global_settings(self, volume)?;
        let config = LocalSettings {
            tolerance: self.tolerance.clone(),
            solver: self.solver.clone(),
        }
        .config()?;
        Ok(if volume {
            Analysis::Volume {
                kind,
                config,
                method,
                heights,
            }
        } else {
            Analysis::Global {
                kind,
                config,
                method,
            }
        })
    }
}

/// The kind: the global region over trunk positions at one height (SIP, grid, Voronoi or
/// trace), with inner and outer bounds.
pub(crate) const GLOBAL_REGION: Kind = Kind {
    name: "global_region",
    keys: fields_of::<GlobalSettings>,
    resolve: |v| typed::<GlobalSettings>(v)?.resolve(false),
};

/// The kind: the global regions over trunk heights and the volume they enclose.
pub(crate) const VOLUME: Kind = Kind {
    name: "volume",
    keys: fields_of::<GlobalSettings>,
    resolve: |v| typed::<GlobalSettings>(v)?.resolve(true),
};
