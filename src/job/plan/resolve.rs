//! [`resolve`]: a parsed job → a validated [`Plan`], the only place job defaults are
//! applied: the model, the stance, the axes and points, the analyses, the run settings, the
//! canonical form and its fingerprint.

use super::*;

pub(super) fn err(file: &str, key: &str, msg: impl Into<String>) -> JobError {
    JobError {
        file: file.to_string(),
        key: key.to_string(),
        message: msg.into(),
    }
}

pub(super) fn num(file: &str, key: &str, v: &toml::Value) -> Result<f64, JobError> {
    let x = match v {
        toml::Value::Float(f) => *f,
        toml::Value::Integer(i) => *i as f64,
        other => {
            return Err(err(
                file,
                key,
                format!("expected a number, found {}", other.type_str()),
            ))
        }
    };
    if !x.is_finite() {
        return Err(err(
            file,
            key,
            format!("{x} is not finite; give a finite number"),
        ));
    }
    Ok(x)
}

/// Checks values against their physical range under `key` (`key[i]` for a list).
pub(super) fn check(file: &str, key: &str, xs: &[f64], r: &bounds::Range) -> Result<(), JobError> {
    r.check_all(xs).map_err(|(i, m)| {
        let at = if xs.len() > 1 {
            format!("{key}[{i}]")
        } else {
            key.to_string()
        };
        err(file, &at, m)
    })
}

/// A friction model under the job's keys: `key` for the model, `edges_key` for the edges.
pub(super) fn friction_of(
    file: &str,
    key: &str,
    edges_key: &str,
    name: &str,
    edges: Option<usize>,
) -> Result<FrictionModel, JobError> {
    crate::analysis::friction(Some(name), edges).map_err(|e: InputError| {
        err(
            file,
            if e.path == "edges" { edges_key } else { key },
            e.message,
        )
    })
}

pub(super) fn param_of(
    file: &str,
    at: &str,
    key: &str,
    model: &RobotModel,
) -> Result<Param, JobError> {
    let trunk = [
        "trunk.x",
        "trunk.y",
        "trunk.z",
        "trunk.roll",
        "trunk.pitch",
        "trunk.yaw",
    ];
    if let Some(i) = trunk.iter().position(|t| *t == key) {
        return Ok(Param::Trunk(i));
    }
    match key {
        "payload_kg" => return Ok(Param::PayloadKg),
        "payload.x" => return Ok(Param::PayloadPosition(0)),
        "payload.y" => return Ok(Param::PayloadPosition(1)),
        "payload.z" => return Ok(Param::PayloadPosition(2)),
        "mu" => return Ok(Param::Mu),
        "friction" => return Ok(Param::Friction),
        "legs" => return Ok(Param::Legs),
        "terrain.roll" => return Ok(Param::Terrain(0)),
        "terrain.pitch" => return Ok(Param::Terrain(1)),
        "feet.dx" => return Ok(Param::FeetOffset(0)),
        "feet.dy" => return Ok(Param::FeetOffset(1)),
        "feet.dz" => return Ok(Param::FeetOffset(2)),
        _ => {}
    }
    let parts: Vec<&str> = key.splitn(2, '.').collect();
    if parts.len() == 2 {
        let kind = match parts[0] {
            "torque_scale" => Some(OverrideKind::TorqueScale),
            "torque_max" => Some(OverrideKind::TorqueMax),
            "torque_min" => Some(OverrideKind::TorqueMin),
            "link_scale" => Some(OverrideKind::LinkScale),
            "mass_scale" => Some(OverrideKind::MassScale),
            _ => None,
        };
        if let Some(k) = kind {
            return Ok(Param::Override(k, parts[1].to_string()));
        }
        if parts[0] == "feet" {
            let sub: Vec<&str> = parts[1].split('.').collect();
            if sub.len() == 2 {
                let names: Vec<String> = model.limbs.iter().map(|l| l.name.clone()).collect();
                let Some(l) = model.limb_index(sub[0]) else {
                    return Err(err(
                        file,
                        at,
                        format!("no limb \"{}\"{}", sub[0], did_you_mean(sub[0], &names)),
                    ));
                };
                if let Some(i) = ["dx", "dy", "dz"].iter().position(|d| *d == sub[1]) {
                    return Ok(Param::FootOffset(l, i));
                }
            }
        }
    }
    let known = [
        "payload_kg",
        "mu",
        "friction",
        "legs",
        "trunk.x",
        "trunk.y",
        "trunk.z",
        "trunk.roll",
        "trunk.pitch",
        "trunk.yaw",
        "terrain.roll",
        "terrain.pitch",
        "feet.dx",
        "feet.dy",
        "feet.dz",
        "feet.<limb>.dx|dy|dz",
        "torque_scale.<joint or class>",
        "torque_max.<joint or class>",
        "torque_min.<joint or class>",
        "link_scale.<joint or class>",
        "mass_scale.<link>",
    ];
    Err(err(
        file,
        at,
        format!(
            "unknown parameter \"{}\"; use one of {}",
            echo(key),
            known.join(", ")
        ),
    ))
}

pub(super) fn legs_of(
    file: &str,
    key: &str,
    names: &[String],
    model: &RobotModel,
    base_feet: &[Option<Vec3>],
) -> Result<Vec<usize>, JobError> {
    if names.is_empty() {
        return Err(err(file, key, "no stance legs; give at least one"));
    }
    let limb_names: Vec<String> = model.limbs.iter().map(|l| l.name.clone()).collect();
    let mut out = Vec::new();
    for n in names {
        let Some(l) = model.limb_index(n) else {
            return Err(err(
                file,
                key,
                format!(
                    "no limb \"{n}\" in model \"{}\"{}; its limbs are {:?}",
                    model.name,
                    did_you_mean(n, &limb_names),
                    limb_names
                ),
            ));
        };
        if out.contains(&l) {
            return Err(err(file, key, format!("limb \"{n}\" listed twice")));
        }
        if base_feet[l].is_none() {
            return Err(err(
                file,
                key,
                format!("limb \"{n}\" has no foothold; add it to [stance.feet]"),
            ));
        }
        out.push(l);
    }
    Ok(out)
}

pub(super) fn value_of(
    file: &str,
    key: &str,
    p: &Param,
    v: &toml::Value,
    model: &RobotModel,
    base: &BaseStance,
    edges: Option<usize>,
) -> Result<Value, JobError> {
    match p {
        Param::Friction => match v {
            toml::Value::String(s) => Ok(Value::Friction(friction_of(
                file,
                key,
                "stance.friction_edges",
                s,
                edges,
            )?)),
            other => Err(err(
                file,
                key,
                format!("expected a friction model name, found {}", other.type_str()),
            )),
        },
        Param::Legs => match v {
            toml::Value::Array(a) => {
                let names: Result<Vec<String>, JobError> = a
                    .iter()
                    .map(|x| {
                        x.as_str()
                            .map(str::to_string)
                            .ok_or_else(|| err(file, key, "each value is a list of limb names"))
                    })
                    .collect();
                Ok(Value::Legs(legs_of(file, key, &names?, model, &base.feet)?))
            }
            other => Err(err(
                file,
                key,
                format!("expected a list of limb names, found {}", other.type_str()),
            )),
        },
        _ => {
            let x = num(file, key, v)?;
            let range = match p {
                Param::Mu => &bounds::MU,
                Param::PayloadKg => &bounds::PAYLOAD,
                Param::Trunk(i) if *i < 3 => &bounds::POSITION,
                Param::Trunk(_) => &bounds::ANGLE,
                Param::Terrain(_) => &bounds::TILT,
                Param::FeetOffset(_) | Param::FootOffset(..) | Param::PayloadPosition(_) => {
                    &bounds::POSITION
                }
                Param::Override(OverrideKind::TorqueMax | OverrideKind::TorqueMin, _) => {
                    &bounds::TORQUE
                }
                Param::Override(..) => &bounds::FACTOR,
                Param::Cycle(i) => &cycle::PARAMETER_RANGES[*i],
                Param::Friction | Param::Legs => unreachable!("handled above"),
            };
            check(file, key, &[x], range)?;
            Ok(Value::Num(x))
        }
    }
}

/// The overrides of a set as parameters, in a fixed order (table, then name).
pub(super) fn override_params(o: &Overrides) -> Vec<Param> {
    let tables = [
        (OverrideKind::TorqueScale, &o.torque_scale),
        (OverrideKind::TorqueMax, &o.torque_max),
        (OverrideKind::TorqueMin, &o.torque_min),
        (OverrideKind::LinkScale, &o.link_scale),
        (OverrideKind::MassScale, &o.mass_scale),
    ];
    tables
        .into_iter()
        .flat_map(|(k, t)| t.keys().map(move |n| Param::Override(k, n.clone())))
        .collect()
}

/// The value of one override in a set, if it is set.
pub(super) fn override_value(o: &Overrides, k: OverrideKind, name: &str) -> Option<f64> {
    let t = match k {
        OverrideKind::TorqueScale => &o.torque_scale,
        OverrideKind::TorqueMax => &o.torque_max,
        OverrideKind::TorqueMin => &o.torque_min,
        OverrideKind::LinkScale => &o.link_scale,
        OverrideKind::MassScale => &o.mass_scale,
    };
    t.get(name).copied()
}

pub(super) fn set_override(o: &mut Overrides, k: OverrideKind, name: &str, x: f64) {
    let t = match k {
        OverrideKind::TorqueScale => &mut o.torque_scale,
        OverrideKind::TorqueMax => &mut o.torque_max,
        OverrideKind::TorqueMin => &mut o.torque_min,
        OverrideKind::LinkScale => &mut o.link_scale,
        OverrideKind::MassScale => &mut o.mass_scale,
    };
    t.insert(name.to_string(), x);
}

/// An `[[analysis]]` table's kind, if it names one.
pub(super) fn kind_of(a: &toml::Value) -> Option<&str> {
    a.get("kind").and_then(|k| k.as_str())
}

/// The `i`-th `[[analysis]]` table, through the registry of kinds, with the note of a former
/// kind name.
pub(super) fn analysis_of(
    file: &str,
    i: usize,
    a: &toml::Value,
) -> Result<(Analysis, Option<String>), JobError> {
    crate::analysis::registry::resolve(toml_to_json(a)).map_err(|e| {
        let key = if e.path.is_empty() {
            format!("analysis[{i}]")
        } else {
            format!("analysis[{i}].{}", e.path)
        };
        err(file, &key, e.message)
    })
}

/// A TOML value as JSON; a non-finite float (JSON has none) as the string that
/// [`crate::analysis::registry::typed`] reports under its key (`is NaN; give a finite
/// number`).
pub(super) fn toml_to_json(v: &toml::Value) -> serde_json::Value {
    use crate::analysis::registry::NON_FINITE;
    match v {
        toml::Value::String(s) => serde_json::json!(s),
        toml::Value::Integer(i) => serde_json::json!(i),
        toml::Value::Float(f) if f.is_nan() => serde_json::json!(format!("{NON_FINITE}NaN")),
        toml::Value::Float(f) if f.is_infinite() => {
            let sign = if *f < 0.0 { "-" } else { "" };
            serde_json::json!(format!("{NON_FINITE}{sign}Infinity"))
        }
        toml::Value::Float(f) => serde_json::json!(f),
        toml::Value::Boolean(b) => serde_json::json!(b),
        toml::Value::Datetime(d) => serde_json::json!(d.to_string()),
        toml::Value::Array(a) => serde_json::Value::Array(a.iter().map(toml_to_json).collect()),
        toml::Value::Table(t) => serde_json::Value::Object(
            t.iter()
                .map(|(k, v)| (k.clone(), toml_to_json(v)))
                .collect(),
        ),
    }
}

/// The nominal stance of `[stance]`, checked against the model; also the pyramid edges
/// given (the axes' friction models use them).
pub(super) fn base_stance(
    file: &str,
    st: &crate::job::spec::StanceSpec,
    base_model: &RobotModel,
) -> Result<(BaseStance, Option<usize>), JobError> {
    let at = |k: &str| format!("stance.{k}");
    let mut trunk = [0.0; 6];
    check(
        file,
        &at("trunk_position"),
        &st.trunk_position,
        &bounds::POSITION,
    )?;
    trunk[..3].copy_from_slice(&st.trunk_position);
    let rpy = st.trunk_rpy.unwrap_or([0.0; 3]);
    check(file, &at("trunk_rpy"), &rpy, &bounds::ANGLE)?;
    trunk[3..].copy_from_slice(&rpy);
    let limb_names: Vec<String> = base_model.limbs.iter().map(|l| l.name.clone()).collect();
    let mut feet = vec![None; base_model.limbs.len()];
    for (l, p) in &st.feet {
        let Some(i) = base_model.limb_index(l) else {
            return Err(err(
                file,
                &format!("stance.feet.{l}"),
                format!(
                    "no limb \"{}\" in model \"{}\"{}",
                    echo(l),
                    base_model.name,
                    did_you_mean(l, &limb_names)
                ),
            ));
        };
        check(file, &format!("stance.feet.{l}"), p, &bounds::POSITION)?;
        feet[i] = Some(*p);
    }
    check(file, &at("mu"), &[st.mu], &bounds::MU)?;
    let edges = st.friction_edges;
    let friction = friction_of(
        file,
        &at("friction"),
        &at("friction_edges"),
        st.friction.as_deref().unwrap_or("pyramid_outer"),
        edges,
    )?;
    let payload_kg = st.payload_kg.unwrap_or(0.0);
    check(file, &at("payload_kg"), &[payload_kg], &bounds::PAYLOAD)?;
    let payload_position = st.payload_position.unwrap_or([0.0; 3]);
    check(
        file,
        &at("payload_position"),
        &payload_position,
        &bounds::POSITION,
    )?;
    let terrain = [
        st.terrain_roll.unwrap_or(0.0),
        st.terrain_pitch.unwrap_or(0.0),
    ];
    check(file, &at("terrain_roll"), &terrain[..1], &bounds::TILT)?;
    check(file, &at("terrain_pitch"), &terrain[1..], &bounds::TILT)?;
    let mut base = BaseStance {
        trunk,
        legs: Vec::new(),
        feet,
        mu: st.mu,
        friction,
        payload_kg,
        payload_position,
        terrain,
    };
    base.legs = legs_of(file, &at("legs"), &st.legs, base_model, &base.feet)?;
    Ok((base, edges))
}

/// The analyses of a region job (with the notes of former kind names): at least one, each
/// validated, no two of one name.
pub(super) fn analyses_of(
    file: &str,
    specs: &[toml::Value],
) -> Result<(Vec<Analysis>, Vec<String>), JobError> {
    if specs.is_empty() {
        return Err(err(file, "analysis", "no analysis: add at least one [[analysis]] with kind = \"feasible\" (or friction, actuation)"));
    }
    let mut analyses = Vec::with_capacity(specs.len());
    let mut notes = Vec::new();
    for (i, a) in specs.iter().enumerate() {
        let (a, note) = analysis_of(file, i, a)?;
        if let Some(n) = note {
            notes.push(format!("{file}: analysis[{i}].kind: {n}"));
        }
        analyses.push(a);
    }
    for (i, a) in analyses.iter().enumerate() {
        if let Some(j) = analyses[..i].iter().position(|b| b.name() == a.name()) {
            return Err(err(
                file,
                &format!("analysis[{i}]"),
                format!(
                    "a second \"{}\" analysis (the first is analysis[{j}]): the rows would share a name; split the job",
                    a.name()
                ),
            ));
        }
    }
    Ok((analyses, notes))
}

/// The job-specific parameter columns, in order: the override and foot-offset parameters of
/// the axes, then of the points, then the job-wide overrides (which shaped every row too;
/// one column with the axes' or points' value where they set the same parameter).
pub(super) fn extra_params_of(
    axes: &[Axis],
    points: &[Vec<(Param, Value)>],
    base_overrides: &Overrides,
) -> Vec<Param> {
    let mut extra_params: Vec<Param> = Vec::new();
    for a in axes {
        if is_extra(&a.param) && !extra_params.contains(&a.param) {
            extra_params.push(a.param.clone());
        }
    }
    for p in points.iter().flatten() {
        if is_extra(&p.0) && !extra_params.contains(&p.0) {
            extra_params.push(p.0.clone());
        }
    }
    for k in override_params(base_overrides) {
        if !extra_params.contains(&k) {
            extra_params.push(k);
        }
    }
    extra_params
}

/// Every override value of the axes and points must build on top of the job-wide overrides.
pub(super) fn check_override_values(
    file: &str,
    model: &ModelDescription,
    base_overrides: &Overrides,
    axes: &[Axis],
    points: &[Vec<(Param, Value)>],
) -> Result<(), JobError> {
    let check_override = |key: &str, p: &Param, v: &Value| -> Result<(), JobError> {
        if let (Param::Override(k, n), Value::Num(x)) = (p, v) {
            let mut o = base_overrides.clone();
            set_override(&mut o, *k, n, *x);
            model.build(&o).map_err(|e| err(file, key, e.message))?;
        }
        Ok(())
    };
    // A value can fail only by its range (checked) or by crossing the other torque limit,
    // which is monotone in the value: the smallest and the largest value of each parameter
    // stand for all of them (one model build each, however long the axis).
    // Per parameter: the smallest and the largest value, each with the key it came from.
    type Extreme = (f64, String);
    let mut extremes: Vec<(&Param, Extreme, Extreme)> = Vec::new();
    let sets =
        axes.iter()
            .flat_map(|a| {
                a.values
                    .iter()
                    .enumerate()
                    .map(move |(i, v)| (format!("axes.\"{}\"[{i}]", a.key), &a.param, v))
            })
            .chain(
                points.iter().enumerate().flat_map(|(i, pt)| {
                    pt.iter().map(move |(p, v)| (format!("points[{i}]"), p, v))
                }),
            );
    for (key, p, v) in sets {
        let (Param::Override(..), Value::Num(x)) = (p, v) else {
            continue;
        };
        match extremes.iter_mut().find(|e| e.0 == p) {
            None => extremes.push((p, (*x, key.clone()), (*x, key))),
            Some(e) => {
                if *x < e.1 .0 {
                    e.1 = (*x, key);
                } else if *x > e.2 .0 {
                    e.2 = (*x, key);
                }
            }
        }
    }
    for (p, lo, hi) in &extremes {
        for (x, key) in [lo, hi] {
            check_override(key, p, &Value::Num(*x))?;
        }
    }
    Ok(())
}

/// Parses and validates a job. `file` names it in errors; `models` resolves the model.
pub fn resolve(
    text: &str,
    file: &str,
    default_name: &str,
    models: &dyn ModelSource,
) -> Result<Plan, JobError> {
    if text.trim_start().starts_with('{') {
        return Err(err(
            file,
            "",
            "this is a JSON problem, not a TOML job: solve it with `legfeas eval FILE` (a job is a .toml file with [model], [stance] and [[analysis]])",
        ));
    }
    let raw: toml::Table = toml::from_str(text).map_err(|e| {
        let line = e
            .span()
            .map(|s| text[..s.start.min(text.len())].matches('\n').count() + 1);
        err(
            &format!("{file}{}", line.map_or(String::new(), |l| format!(":{l}"))),
            "",
            format!("{}; fix the TOML syntax", e.message().trim()),
        )
    })?;
    let spec: JobSpec =
        serde_path_to_error::deserialize(toml::Value::Table(raw.clone())).map_err(|e| {
            let path = e.path().to_string();
            let inner = e.into_inner().to_string();
            let hint = if inner.contains("unknown field") {
                "; remove it or fix its spelling"
            } else {
                ""
            };
            err(
                file,
                if path == "." { "" } else { &path },
                format!("{}{hint}", inner.trim()),
            )
        })?;
    if spec.schema_version != JOB_SCHEMA_VERSION {
        return Err(err(
            file,
            "schema_version",
            format!(
                "this engine reads schema_version = {JOB_SCHEMA_VERSION}, the job says {}",
                spec.schema_version
            ),
        ));
    }
    let name = spec
        .name
        .clone()
        .unwrap_or_else(|| default_name.to_string());
    if name.is_empty()
        || name.len() > 200
        || name.contains('/')
        || name.chars().any(char::is_control)
        || name == "."
        || name == ".."
    {
        return Err(err(
            file,
            "name",
            format!(
                "\"{}\": give a name of 1 to 200 characters without '/' or control characters",
                echo(&name)
            ),
        ));
    }
    if spec.cycle.is_some()
        || spec
            .analyses
            .iter()
            .any(|a| kind_of(a) == Some("limit_cycle"))
    {
        return resolve_cycles(text, file, name, raw, spec);
    }
    let Some(model_spec) = &spec.model else {
        return Err(err(
            file,
            "model",
            "missing: name the robot, e.g. [model] name = \"hyq\"",
        ));
    };
    let Some(st) = &spec.stance else {
        return Err(err(
            file,
            "stance",
            "missing: give the nominal [stance] (trunk_position, legs, feet, mu)",
        ));
    };
    let model = models
        .describe(&model_spec.name)
        .map_err(|e| err(file, &format!("model.name ({})", e.path), e.message))?;
    let base_overrides = model_spec.overrides.clone().unwrap_or_default();
    let base_model = model
        .build(&base_overrides)
        .map_err(|e| err(file, "model.overrides", e.to_string()))?;
    let (base, edges) = base_stance(file, st, &base_model)?;
    // Axes, points, samples.
    let (axes, points) = parse_grid(
        file,
        &spec,
        &|at, k| param_of(file, at, k, &base_model),
        &|at, p, v| value_of(file, at, p, v, &base_model, &base, edges),
    )?;
    let seed = spec.seed.unwrap_or(0);
    let grid_params: Vec<Param> = axes
        .iter()
        .map(|a| a.param.clone())
        .chain(points.iter().flatten().map(|(p, _)| p.clone()))
        .collect();
    let samples = samples_of(
        file,
        spec.samples.as_ref(),
        seed,
        &grid_params,
        &|at, k| param_of(file, at, k, &base_model),
        &|at, p, v| value_of(file, at, p, v, &base_model, &base, edges),
    )?;
    let (analyses, notes) = analyses_of(file, &spec.analyses)?;
    let mut samples = samples;
    if let Some(a) = samples.as_mut().and_then(|s| s.adaptive.as_mut()) {
        a.analysis = analyses
            .iter()
            .map(|x| x.name())
            .find(|n| ["friction", "actuation", "feasible"].contains(n))
            .ok_or_else(|| err(file, "samples.method", "adaptive samples are decided by a local region analysis: add an [[analysis]] of kind \"feasible\", \"actuation\" or \"friction\""))?;
    }
    let mut extra_params = extra_params_of(&axes, &points, &base_overrides);
    // Sampled foot offsets get their columns like the axes' (the trunk, terrain, μ and
    // payload have columns of their own).
    for d in samples.iter().flat_map(|s| &s.dims) {
        if let Some(p) = d.param.as_ref().filter(|p| is_extra(p)) {
            if !extra_params.contains(p) {
                extra_params.push(p.clone());
            }
        }
    }
    check_override_values(file, &model, &base_overrides, &axes, &points)?;
    let extra_columns = extra_params
        .iter()
        .map(|p| column_of(p, &base_model))
        .collect();
    let work = Work::Regions(RegionWork {
        model,
        base_overrides,
        base_model,
        base,
        analyses,
    });
    let mut plan = finish(
        text,
        file,
        name,
        raw,
        &spec,
        seed,
        points,
        axes,
        samples,
        work,
        extra_columns,
        extra_params,
    )?;
    plan.notes = notes;
    Ok(plan)
}

/// The model name and hash of a work.
pub(super) fn model_identity(work: &Work) -> (String, String) {
    match work {
        Work::Regions(r) => (r.base_model.name.clone(), r.model.hash.clone()),
        Work::Cycles(c) => {
            use sha2::{Digest, Sha256};
            let mut h = Sha256::new();
            h.update(format!("{:?}", c.params).as_bytes());
            (
                "hyq_bounding".into(),
                h.finalize().iter().map(|b| format!("{b:02x}")).collect(),
            )
        }
    }
}

/// The part of resolution shared by every job: the grid size guard, run settings, canonical
/// form and fingerprint.
#[allow(clippy::too_many_arguments)]
pub(super) fn finish(
    text: &str,
    file: &str,
    name: String,
    raw: toml::Table,
    spec: &JobSpec,
    seed: u64,
    points: Vec<Vec<(Param, Value)>>,
    axes: Vec<Axis>,
    samples: Option<Samples>,
    work: Work,
    extra_columns: Vec<String>,
    extra_params: Vec<Param>,
) -> Result<Plan, JobError> {
    let run = spec.run.clone();
    let max_tasks = run
        .as_ref()
        .and_then(|r| r.max_tasks)
        .unwrap_or(DEFAULT_MAX_TASKS);
    let mut n_tasks: u64 = points.len() as u64;
    let mut sizes = vec![format!("{} point(s)", points.len())];
    for a in &axes {
        n_tasks = n_tasks.saturating_mul(a.values.len() as u64);
        sizes.push(format!("{} × {}", a.key, a.values.len()));
    }
    if let Some(s) = &samples {
        n_tasks = n_tasks.saturating_mul(s.n as u64);
        sizes.push(format!("samples × {}", s.n));
    }
    if let Work::Cycles(c) = &work {
        n_tasks = n_tasks.saturating_mul(c.stance_times.len() as u64);
        sizes.push(format!("stance times × {}", c.stance_times.len()));
    }
    if n_tasks > max_tasks {
        return Err(err(file, "axes", format!("the grid has {n_tasks} tasks ({}), more than run.max_tasks = {max_tasks}; shrink the axes or raise run.max_tasks", sizes.join(", "))));
    }
    if max_tasks > bounds::MAX_TASKS {
        return Err(err(
            file,
            "run.max_tasks",
            format!("{max_tasks}: at most {}", bounds::MAX_TASKS),
        ));
    }
    let chunk_size = run.as_ref().and_then(|r| r.chunk_size).unwrap_or(64);
    if !(1..=bounds::MAX_CHUNK_SIZE).contains(&chunk_size) {
        return Err(err(
            file,
            "run.chunk_size",
            format!("{chunk_size}: give 1 to {} tasks", bounds::MAX_CHUNK_SIZE),
        ));
    }
    let mut round_start = Vec::new();
    if let Some(s) = samples.as_ref().filter(|s| s.adaptive.is_some()) {
        let grid = n_tasks / s.n as u64;
        round_start = round_starts(s, grid, chunk_size as u64);
        n_tasks = *round_start.last().expect("two entries at least");
        if n_tasks > max_tasks {
            return Err(err(file, "samples", format!("the adaptive rounds make {n_tasks} tasks (task ids), more than run.max_tasks = {max_tasks}; lower rounds or per_round, or raise run.max_tasks")));
        }
    }
    let n_chunks = n_tasks.div_ceil(chunk_size as u64);
    if n_chunks > bounds::MAX_CHUNKS {
        return Err(err(
            file,
            "run.chunk_size",
            format!(
                "{n_tasks} tasks in chunks of {chunk_size} make {n_chunks} chunks (part files), more than {}; raise run.chunk_size",
                bounds::MAX_CHUNKS
            ),
        ));
    }
    let max_failed_fraction = run
        .as_ref()
        .and_then(|r| r.max_failed_fraction)
        .unwrap_or(0.01);
    if !(0.0..=1.0).contains(&max_failed_fraction) {
        return Err(err(
            file,
            "run.max_failed_fraction",
            "must be between 0 and 1",
        ));
    }
    let output = spec.output.clone().unwrap_or_else(|| format!("out/{name}"));
    if output.trim().is_empty() || output.len() > 4096 || output.contains('\0') {
        return Err(err(
            file,
            "output",
            format!(
                "\"{}\" is not an output directory; give a path, e.g. output = \"out/{name}\" (or leave it out)",
                echo(&output)
            ),
        ));
    }
    // Canonical form and fingerprint.
    let mut canonical = toml_to_json(&toml::Value::Table(raw));
    if let Some(o) = canonical.as_object_mut() {
        o.remove("output");
        if let Some(r) = o.get_mut("run").and_then(|r| r.as_object_mut()) {
            r.remove("max_failed_fraction");
        }
    }
    let (model_name, model_hash) = model_identity(&work);
    let fingerprint = {
        use sha2::{Digest, Sha256};
        let mut h = Sha256::new();
        h.update(serde_json::to_string(&canonical).unwrap().as_bytes());
        h.update(model_hash.as_bytes());
        h.update(env!("CARGO_PKG_VERSION").as_bytes());
        h.update(OUTPUT_SCHEMA_VERSION.to_le_bytes());
        h.finalize()
            .iter()
            .map(|b| format!("{b:02x}"))
            .collect::<String>()
    };
    Ok(Plan {
        name,
        output,
        seed,
        job_text: text.to_string(),
        canonical,
        fingerprint,
        model_name,
        model_hash,
        points,
        axes,
        samples,
        work,
        chunk_size,
        n_tasks,
        max_failed_fraction,
        extra_columns,
        extra_params,
        round_start,
        notes: Vec::new(),
    })
}

/// The axes (`[axes]`, sorted by key) and points (`[[points]]`, at least one, possibly empty)
/// of a job, with the parameter and value parsers of its kind; a parameter set in both is an
/// error.
pub(super) type ParamFn<'a> = dyn Fn(&str, &str) -> Result<Param, JobError> + 'a;
pub(super) type ValueFn<'a> = dyn Fn(&str, &Param, &toml::Value) -> Result<Value, JobError> + 'a;

#[allow(clippy::type_complexity)]
pub(super) fn parse_grid(
    file: &str,
    spec: &JobSpec,
    param: &ParamFn,
    value: &ValueFn,
) -> Result<(Vec<Axis>, Vec<Vec<(Param, Value)>>), JobError> {
    let mut axes = Vec::new();
    for (k, v) in &spec.axes {
        let key = format!("axes.\"{k}\"");
        let p = param(&key, k)?;
        let values = axis_list(file, &key, v)?
            .iter()
            .enumerate()
            .map(|(i, x)| value(&format!("{key}[{i}]"), &p, x))
            .collect::<Result<Vec<_>, _>>()?;
        axes.push(Axis {
            key: k.clone(),
            param: p,
            values,
        });
    }
    if spec.points.len() > bounds::MAX_POINTS {
        return Err(err(
            file,
            "points",
            format!(
                "{} [[points]]; a job has at most {} (split the sweep into jobs)",
                spec.points.len(),
                bounds::MAX_POINTS
            ),
        ));
    }
    let mut points = Vec::new();
    for (i, pt) in spec.points.iter().enumerate() {
        let mut set = Vec::new();
        for (k, v) in pt {
            let key = format!("points[{i}].\"{k}\"");
            let p = param(&key, k)?;
            if axes.iter().any(|a: &Axis| a.param == p) {
                return Err(err(
                    file,
                    &key,
                    format!("\"{k}\" is also an axis; set it in one place"),
                ));
            }
            let x = value(&key, &p, v)?;
            set.push((p, x));
        }
        points.push(set);
    }
    if points.is_empty() {
        points.push(Vec::new());
    }
    Ok((axes, points))
}

/// The values of an axis: a non-empty list.
pub(super) fn axis_list<'a>(
    file: &str,
    key: &str,
    v: &'a toml::Value,
) -> Result<&'a Vec<toml::Value>, JobError> {
    match v {
        toml::Value::Array(vals) if vals.len() > bounds::MAX_AXIS_VALUES => Err(err(
            file,
            key,
            format!(
                "{} values; an axis has at most {} (split the sweep into jobs)",
                vals.len(),
                bounds::MAX_AXIS_VALUES
            ),
        )),
        toml::Value::Array(vals) if !vals.is_empty() => Ok(vals),
        toml::Value::Array(_) => Err(err(file, key, "empty axis: give at least one value")),
        other => Err(err(
            file,
            key,
            format!("an axis is a list of values, found {}", other.type_str()),
        )),
    }
}
