//! Figures for `legfeas plot` (SPEC-free convenience: the numbers come from `eval` and from
//! datasets, the drawing from [`crate::plot`]).
//!
//! A dataset's rows come from [`crate::store::rows`] (columns by name, numbers and text).

use crate::eval::{solve, Problem, Solution, Workspace};
use crate::feasibility::{compute_region, RegionKind, RegionWorkspace};
use crate::global::{sip, SipConfig};
use crate::plot::{LayerKind, LineChart, RegionFigure, RegionLayer, Series, Slice, SlicesFigure};
use crate::store::rows::{Batch, Col};
use std::path::Path;

use super::{read_problem, Error};
use crate::job::plan::REGIONS_TABLE;
use crate::store::schema::names;

fn fig(message: String) -> Error {
    Error::Figure(message)
}

/// The friction, actuation and feasible regions of a region problem (raw or on a model)
/// overlaid, with the reachable region (32 rays) and the global feasible region by SIP
/// (32 directions) for a model problem,
/// the projected feet, the CoM and its margin in the feasible region.
pub fn regions(path: &Path) -> Result<RegionFigure, Error> {
    let problem = read_problem(path)?;
    let mut ws = RegionWorkspace::new();
    let (stance, config, com, title, global, reach) = match &problem {
        Problem::Region(p) => (p.stance.clone(), p.config, p.com, "regions".to_string(), None, None),
        Problem::ModelRegion(p) => {
            let built = crate::robot::stance::build_stance(&p.model, &p.spec);
            let crate::robot::stance::StanceOutcome::Ready(ms) = built else {
                return Err(fig(format!("{}: a foothold is out of reach (IK): nothing to draw", path.display())));
            };
            let g = sip(&p.model, &p.spec, RegionKind::Feasible, &p.config, &SipConfig::default(), &mut ws);
            let r = crate::analysis::reachable::reachable_region(&p.model, &p.spec, &Default::default());
            (ms.stance, p.config, Some([ms.com[0], ms.com[1]]), format!("{} regions", p.model.name), Some(g), Some(r))
        }
        _ => return Err(fig(format!("{}: `plot regions` takes a friction, actuation or feasible problem (README: `legfeas eval`, region problems)", path.display()))),
    };
    let mut layers = Vec::new();
    // The reachable region (kinematics only) is the widest: drawn at the back.
    if let Some(r) = reach {
        layers.push(RegionLayer {
            label: format!(
                "reachable, kinematics only ({:.3} m², {})",
                r.polygon.area(),
                r.status
            ),
            polygon: r.polygon.vertices().to_vec(),
            kind: LayerKind::Reachable,
            dashed: false,
        });
    }
    let mut margin = None;
    for kind in [
        RegionKind::Friction,
        RegionKind::Actuation,
        RegionKind::Feasible,
    ] {
        if kind != RegionKind::Friction && !(0..stance.contacts.len()).all(|i| stance.actuated(i)) {
            continue;
        }
        let r = compute_region(&stance, kind, &config, &mut ws);
        if kind == RegionKind::Feasible {
            margin = com
                .and_then(|c| r.polygon.signed_distance(c))
                .map(|m| (m, "feasible".to_string()));
        }
        layers.push(RegionLayer {
            label: format!("{} ({:.3} m², {})", kind.name(), r.area, r.status.name()),
            polygon: r.polygon.vertices().to_vec(),
            kind: LayerKind::of_analysis(kind.name()),
            dashed: false,
        });
    }
    if let Some(g) = global {
        // Dashed when SIP did not converge: its polygon is not the final answer.
        let converged = g.status.name() == "ok";
        layers.push(RegionLayer {
            label: format!(
                "global feasible, SIP ({:.3} m², {}{})",
                g.area,
                g.status.name(),
                if converged { "" } else { ": dashed, not final" }
            ),
            polygon: g.region.vertices().to_vec(),
            kind: LayerKind::Global,
            dashed: !converged,
        });
        layers.push(RegionLayer {
            label: format!("its convex hull, the thesis's G ({:.3} m²)", g.hull_area),
            polygon: g.hull.vertices().to_vec(),
            kind: LayerKind::GlobalHull,
            dashed: true,
        });
        // The uncertainty band: between the certified inner and the outer bound.
        for (name, p, a) in [
            ("outer", &g.bounds.outer, g.bounds.area_outer),
            ("inner", &g.bounds.inner, g.bounds.area_inner),
        ] {
            layers.push(RegionLayer {
                label: format!("global, {name} bound ({a:.3} m²)"),
                polygon: p.vertices().to_vec(),
                kind: LayerKind::Bound,
                dashed: true,
            });
        }
    }
    Ok(RegionFigure {
        title,
        layers,
        feet: stance
            .contacts
            .iter()
            .map(|c| [c.position[0], c.position[1]])
            .collect(),
        com,
        margin,
    })
}

/// A volume problem's slices and areas.
pub fn volume(path: &Path) -> Result<SlicesFigure, Error> {
    let problem = read_problem(path)?;
    let Problem::Volume(_) = &problem else {
        return Err(fig(format!(
            "{}: `plot volume` takes a volume problem (README: global regions and volumes)",
            path.display()
        )));
    };
    let Solution::Volume { volume, kind } = solve(&problem, &mut Workspace::default()) else {
        unreachable!()
    };
    Ok(SlicesFigure {
        title: format!(
            "{} volume ({})",
            kind.name(),
            path.file_stem().and_then(|s| s.to_str()).unwrap_or("")
        ),
        volume: volume.volume,
        slices: volume
            .slices
            .iter()
            .map(|s| Slice {
                height: s.height,
                status: s.status.name().to_string(),
                area: s.region.area,
                polygon: s.region.region.vertices().to_vec(),
            })
            .collect(),
    })
}

/// `max |λ|` of the bounding limit cycles against stance time (a limit_cycle problem).
pub fn cycles(path: &Path) -> Result<LineChart, Error> {
    let problem = read_problem(path)?;
    let Problem::LimitCycle(_) = &problem else {
        return Err(fig(format!(
            "{}: `plot cycles` takes a limit_cycle problem (README: limit cycles)",
            path.display()
        )));
    };
    let Solution::LimitCycle { cycles, .. } = solve(&problem, &mut Workspace::default()) else {
        unreachable!()
    };
    let pts = cycles
        .iter()
        .filter(|c| c.status == crate::cycle::CycleStatus::Converged)
        .map(|c| (1e3 * c.stance_time, c.max_abs_eigenvalue))
        .collect();
    let missing = cycles
        .iter()
        .filter(|c| c.status != crate::cycle::CycleStatus::Converged)
        .map(|c| (1e3 * c.stance_time, c.status.name().to_string()))
        .collect();
    Ok(LineChart {
        title: "bounding limit cycles: stability against stance time".into(),
        x_label: "stance time (ms)".into(),
        y_label: "max |λ| of the Poincaré map".into(),
        series: vec![Series {
            label: "max |λ|".into(),
            points: pts,
            missing,
        }],
        reference: Some((1.0, "|λ| = 1 (stability limit)".into())),
        scatter: false,
    })
}

/// Every record batch of a dataset's `regions` table, part by part (read by the store).
/// A limit-cycle dataset, or no dataset, is named as such with what reads it.
fn batches(dataset: &Path) -> Result<Vec<Batch>, Error> {
    use crate::job::plan::CYCLES_TABLE;
    if !dataset.join(REGIONS_TABLE).is_dir() {
        return Err(fig(if dataset.join(CYCLES_TABLE).is_dir() {
            format!(
                "{}: the dataset holds the {CYCLES_TABLE} table (a [cycle] job), not {REGIONS_TABLE}: `plot study` and `plot rows` draw {REGIONS_TABLE} rows; read {CYCLES_TABLE}/*.parquet with DuckDB, polars or pyarrow (README: Output dataset), or draw a limit_cycle problem with `legfeas plot cycles`",
                dataset.display()
            )
        } else {
            format!(
                "{}: not a legfeas dataset (no {REGIONS_TABLE}/ or {CYCLES_TABLE}/ folder); give the output directory of a job (`legfeas run` prints it)",
                dataset.display()
            )
        }));
    }
    Ok(crate::store::rows::read(dataset, REGIONS_TABLE)?)
}

fn col<'a>(b: &'a Batch, name: &str) -> Result<Col<'a>, Error> {
    b.column(name).map_err(fig)
}

/// For a filter that matched nothing: each filter's column and the values it has (at
/// most 12 shown), e.g. `; the dataset has payload_kg = 0, 10, 20`.
fn present(dataset: &Path, filters: &[(String, String)]) -> Result<String, Error> {
    let mut out = String::new();
    for (k, v) in filters {
        let mut seen = std::collections::BTreeSet::new();
        for b in batches(dataset)? {
            let c = col(&b, k)?;
            for i in 0..b.num_rows() {
                if let Some(t) = c.text(i) {
                    seen.insert(t);
                }
            }
        }
        // Numbers in numeric order, text quoted.
        let mut vals: Vec<String> = seen.into_iter().collect();
        let numeric = vals.iter().all(|t| t.parse::<f64>().is_ok());
        if numeric {
            vals.sort_by(|a, b| {
                let (x, y) = (a.parse::<f64>().unwrap(), b.parse::<f64>().unwrap());
                x.total_cmp(&y)
            });
        }
        let shown: Vec<String> = vals
            .iter()
            .take(12)
            .map(|t| {
                if numeric {
                    t.clone()
                } else {
                    format!("\"{}\"", crate::bounds::echo(t))
                }
            })
            .collect();
        let more = if vals.len() > 12 {
            format!(" and {} more", vals.len() - 12)
        } else {
            String::new()
        };
        out.push_str(&format!(
            "; --where {k}={}: the dataset has {k} = {}{more}",
            crate::bounds::echo(v),
            shown.join(", ")
        ));
    }
    Ok(out)
}

/// The rows of `b` that match every `COLUMN=VALUE` (numbers compared as numbers).
fn matching(b: &Batch, filters: &[(String, String)]) -> Result<Vec<usize>, Error> {
    let cf: Vec<(Col, &String)> = filters
        .iter()
        .map(|(k, v)| col(b, k).map(|c| (c, v)))
        .collect::<Result<_, _>>()?;
    Ok((0..b.num_rows())
        .filter(|&i| {
            cf.iter().all(|(c, v)| match (c.num(i), v.parse::<f64>()) {
                (Some(a), Ok(x)) => (a - x).abs() <= 1e-12 * (1.0 + x.abs()),
                _ => c.text(i).as_deref() == Some(v.as_str()),
            })
        })
        .collect())
}

/// The task inputs of row `i`: the columns before `status` but the ids and the analysis
/// (design axes, stance, trunk pose, overrides), as text.
fn inputs(b: &Batch, i: usize) -> Vec<(String, String)> {
    let mut out = Vec::new();
    for name in b.names() {
        if name == "status" {
            break;
        }
        if [names::TASK_ID, "chunk_id", names::ANALYSIS].contains(&name.as_str()) {
            continue;
        }
        if let Ok(c) = col(b, &name) {
            let text = c.text(i).unwrap_or_else(|| "null".into());
            out.push((name, text));
        }
    }
    out
}

/// An axis label from a column name: its unit suffix as a unit (`payload_kg` →
/// `payload (kg)`, `area_m2` → `area (m²)`).
pub(crate) fn axis_label(column: &str) -> String {
    const UNITS: [(&str, &str); 8] = [
        ("_m2", "m²"),
        ("_m3", "m³"),
        ("_kg", "kg"),
        ("_us", "µs"),
        ("_rad", "rad"),
        ("_ms", "ms"),
        ("_m", "m"),
        ("_s", "s"),
    ];
    for (suffix, unit) in UNITS {
        if let Some(stem) = column.strip_suffix(suffix) {
            return format!("{} ({unit})", stem.replace('_', " "));
        }
    }
    column.replace('_', " ")
}

fn filters_text(filters: &[(String, String)]) -> String {
    filters
        .iter()
        .map(|(k, v)| format!("{k}={v}"))
        .collect::<Vec<_>>()
        .join(", ")
}

/// A design-study chart from a dataset: `y` against `x`, one line per value of `lines`,
/// over the rows of `analysis` that match every `key=value` of `filters`. Rows without a
/// `y` (an empty region has no margin) are gap markers. Several rows on one `x` of one
/// line (two stances mixed into a sawtooth) are refused, naming the columns that tell
/// them apart, unless `allow_mixed`; then they are drawn and the warning is returned.
pub fn study(
    dataset: &Path,
    analysis: &str,
    x: &str,
    y: &str,
    lines: Option<&str>,
    filters: &[(String, String)],
    allow_mixed: bool,
) -> Result<(LineChart, Vec<String>), Error> {
    type Line = (Vec<(f64, f64)>, Vec<(f64, String)>);
    let mut groups: std::collections::BTreeMap<String, Line> = Default::default();
    // Per line and x: the first row's inputs, and the columns in which later rows differ.
    type Seen = (
        Vec<(String, String)>,
        std::collections::BTreeSet<String>,
        usize,
    );
    let mut at: std::collections::BTreeMap<(String, u64), Seen> = Default::default();
    let mut f = filters.to_vec();
    f.push((names::ANALYSIS.into(), analysis.into()));
    for b in batches(dataset)? {
        let (cx, cy, cs) = (col(&b, x)?, col(&b, y)?, col(&b, "status")?);
        let cl = lines.map(|l| col(&b, l)).transpose()?;
        for i in matching(&b, &f)? {
            let Some(px) = cx.num(i) else { continue };
            let key = match (&cl, lines) {
                (Some(c), Some(name)) => {
                    format!("{name} = {}", c.text(i).unwrap_or("null".into()))
                }
                _ => y.to_string(),
            };
            let line = groups.entry(key.clone()).or_default();
            match cy.num(i) {
                Some(py) => line.0.push((px, py)),
                None => line.1.push((px, cs.text(i).unwrap_or_default())),
            }
            let here = inputs(&b, i);
            let e = at
                .entry((key, px.to_bits()))
                .or_insert_with(|| (here.clone(), Default::default(), 0));
            e.2 += 1;
            for ((k, v), (_, w)) in here.iter().zip(&e.0) {
                if v != w && k != x {
                    e.1.insert(k.clone());
                }
            }
        }
    }
    if groups.is_empty() {
        return Err(fig(format!(
            "{}: no row of analysis \"{analysis}\" matches{}",
            dataset.display(),
            present(dataset, &f)?
        )));
    }
    let mut warnings = Vec::new();
    if let Some(((line, xb), (_, differ, n))) = at.iter().find(|(_, v)| v.2 > 1) {
        let cols: Vec<&str> = differ.iter().map(String::as_str).collect();
        let msg = format!(
            "{n} rows fall on {x} = {} of the line \"{line}\"{}: keep one with --where COLUMN=VALUE, give each its line with --lines COLUMN, or draw them anyway with --allow-mixed",
            f64::from_bits(*xb),
            if cols.is_empty() {
                String::new()
            } else {
                format!(" (they differ in {})", cols.join(", "))
            }
        );
        if !allow_mixed {
            return Err(fig(format!("{}: {msg}", dataset.display())));
        }
        warnings.push(msg);
    }
    let series = groups
        .into_iter()
        .map(|(label, (mut points, mut missing))| {
            // Whatever the order of the parts (their grouping follows the run's timing).
            points.sort_by(|a, b| a.0.total_cmp(&b.0).then(a.1.total_cmp(&b.1)));
            missing.sort_by(|a, b| a.0.total_cmp(&b.0).then(a.1.cmp(&b.1)));
            Series {
                label,
                points,
                missing,
            }
        })
        .collect();
    let mut title = format!(
        "{} — {analysis}: {y} against {x}",
        dataset.file_name().and_then(|s| s.to_str()).unwrap_or("")
    );
    if !filters.is_empty() {
        title.push_str(&format!(" ({})", filters_text(filters)));
    }
    Ok((
        LineChart {
            title,
            x_label: axis_label(x),
            y_label: axis_label(y),
            series,
            reference: None,
            scatter: false,
        },
        warnings,
    ))
}

/// The samples of a sampled dataset (`[samples]`) projected on two columns, one colour
/// per answer: `feasible` (status ok, margin ≥ 0), `infeasible` (status ok, margin < 0),
/// or the status where the region failed; the rows of `analysis` that match every
/// `--where`.
pub fn samples(
    dataset: &Path,
    analysis: &str,
    x: &str,
    y: &str,
    filters: &[(String, String)],
) -> Result<LineChart, Error> {
    let mut groups: std::collections::BTreeMap<String, Vec<(f64, f64)>> = Default::default();
    let mut f = filters.to_vec();
    f.push((names::ANALYSIS.into(), analysis.into()));
    let mut any_sample = false;
    for b in batches(dataset)? {
        let (cx, cy) = (col(&b, x)?, col(&b, y)?);
        let (cs, cm, cid) = (
            col(&b, "status")?,
            col(&b, "margin_m")?,
            col(&b, "sample_id")?,
        );
        for i in matching(&b, &f)? {
            let (Some(px), Some(py)) = (cx.num(i), cy.num(i)) else {
                continue;
            };
            any_sample |= cid.num(i).is_some();
            let status = cs.text(i).unwrap_or_default();
            let key = match (status.as_str(), cm.num(i)) {
                ("ok", Some(m)) if m >= 0.0 => "feasible (margin ≥ 0)".to_string(),
                ("ok", _) => "infeasible (margin < 0)".to_string(),
                (other, _) => other.to_string(),
            };
            groups.entry(key).or_default().push((px, py));
        }
    }
    if groups.is_empty() {
        return Err(fig(format!(
            "{}: no {analysis} rows{} to draw",
            dataset.display(),
            if filters.is_empty() {
                String::new()
            } else {
                format!(" with {}", filters_text(filters))
            }
        )));
    }
    if !any_sample {
        return Err(fig(format!(
            "{}: the rows have no sample_id: the job has no [samples]; `plot study` draws a grid",
            dataset.display()
        )));
    }
    let mut title = format!(
        "{} — {analysis} samples: {y} against {x}",
        dataset.file_name().and_then(|s| s.to_str()).unwrap_or("")
    );
    if !filters.is_empty() {
        title.push_str(&format!(" ({})", filters_text(filters)));
    }
    Ok(LineChart {
        title,
        x_label: axis_label(x),
        y_label: axis_label(y),
        series: groups
            .into_iter()
            .map(|(label, mut points)| {
                // The same figure whatever the order of the parts.
                points.sort_by(|a, b| a.0.total_cmp(&b.0).then(a.1.total_cmp(&b.1)));
                Series {
                    label: format!("{label}: {}", points.len()),
                    points,
                    missing: Vec::new(),
                }
            })
            .collect(),
        reference: None,
        scatter: true,
    })
}

/// The regions of the dataset rows that match every `COLUMN=VALUE` (e.g. one task's
/// analyses) overlaid, with the CoM and its margin in the first feasible row. Each row is
/// labelled by its analysis and the task inputs in which the rows shown differ (a
/// volume row's height among them); the colours are the analyses' (as `plot regions`).
/// The dataset does not store footholds, so no feet are drawn.
pub fn rows(dataset: &Path, filters: &[(String, String)]) -> Result<RegionFigure, Error> {
    /// A row found: task id, analysis, inputs, polygon, CoM, margin.
    struct Found {
        task: f64,
        analysis: String,
        inputs: Vec<(String, String)>,
        polygon: Vec<[f64; 2]>,
        com: Option<[f64; 2]>,
        margin: Option<f64>,
    }
    let mut found: Vec<Found> = Vec::new();
    for b in batches(dataset)? {
        let (ca, ct) = (col(&b, names::ANALYSIS)?, col(&b, names::TASK_ID)?);
        let (cx, cy, cm) = (
            col(&b, names::COM_X)?,
            col(&b, names::COM_Y)?,
            col(&b, names::MARGIN)?,
        );
        for i in matching(&b, filters)? {
            let polygon = b.pairs(names::VERTICES, i).map_err(fig)?;
            found.push(Found {
                task: ct.num(i).unwrap_or(f64::INFINITY),
                analysis: ca.text(i).unwrap_or_default(),
                inputs: inputs(&b, i),
                polygon,
                com: cx.num(i).zip(cy.num(i)).map(|(x, y)| [x, y]),
                margin: cm.num(i),
            });
        }
    }
    // In task order, whatever parts the run wrote (their grouping follows the run's
    // timing): the CoM of the first row, the margin of the first feasible one.
    found.sort_by(|a, b| a.task.total_cmp(&b.task).then(a.analysis.cmp(&b.analysis)));
    let com = found.iter().find_map(|r| r.com);
    let margin = found
        .iter()
        .find(|r| r.analysis == "feasible")
        .and_then(|r| r.margin.map(|m| (m, format!("feasible (task {})", r.task))));
    // The inputs in which the rows shown differ name them.
    let differ: Vec<usize> = match found.first() {
        Some(first) => (0..first.inputs.len())
            .filter(|&k| found.iter().any(|r| r.inputs.get(k) != first.inputs.get(k)))
            .collect(),
        None => Vec::new(),
    };
    let mut layers: Vec<RegionLayer> = found
        .into_iter()
        .map(|r| {
            let Found {
                task,
                analysis,
                inputs,
                polygon,
                ..
            } = r;
            let what: Vec<String> = differ
                .iter()
                .filter_map(|&k| inputs.get(k))
                .map(|(c, v)| format!("{c}={v}"))
                .collect();
            RegionLayer {
                label: if what.is_empty() {
                    format!("{analysis} (task {task})")
                } else {
                    format!("{analysis}: {} (task {task})", what.join(", "))
                },
                kind: LayerKind::of_analysis(&analysis),
                dashed: false,
                polygon,
            }
        })
        .collect();
    if layers.is_empty() {
        return Err(fig(format!(
            "{}: no row matches{}",
            dataset.display(),
            present(dataset, filters)?
        )));
    }
    // The largest region at the back.
    let area = |p: &[[f64; 2]]| {
        (0..p.len())
            .map(|k| {
                let (a, b) = (p[k], p[(k + 1) % p.len()]);
                a[0] * b[1] - a[1] * b[0]
            })
            .sum::<f64>()
            .abs()
    };
    layers.sort_by(|a, b| area(&b.polygon).total_cmp(&area(&a.polygon)));
    Ok(RegionFigure {
        title: format!(
            "{} rows: {}",
            dataset.file_name().and_then(|s| s.to_str()).unwrap_or(""),
            filters_text(filters)
        ),
        layers,
        feet: Vec::new(),
        com,
        margin,
    })
}
