//! Layer 7 (eval) — the JSON mirror of SPEC §4 and its validation.
//!
//! The `*Spec` structs mirror the JSON one to one (`deny_unknown_fields`, `Option` for the
//! optional keys); [`parse`] is the only place defaults are applied and values checked.

use super::{
    FwpProblem, GlobalRegionProblem, InputError, KinematicsProblem, LimitCycleProblem,
    ModelRegionProblem, ModelSource, Problem, ReachableProblem, RegionProblem, ShippedModels,
};
use crate::analysis::cycle::ParametersSpec;
use crate::analysis::reachable::ReachSettings;
use crate::analysis::registry::{self, typed, NON_FINITE};
use crate::analysis::wrench::RateSettings;
use crate::analysis::{self, check, Analysis};
use crate::bounds::{self, echo};
use crate::feasibility::{
    ComBox, Contact, ContactKind, FrictionModel, LegActuation, RegionConfig, RegionKind,
    SharedActuation, Stance,
};
use crate::global::GlobalMethod;
use crate::lp::Backend;
use crate::math::*;
use crate::robot::model::did_you_mean;
use crate::robot::stance::{LimbContact, ModelStanceSpec, Payload, TrunkPose};
use crate::robot::Overrides;
use crate::wrench::Centre;
use serde::Deserialize;
use std::collections::BTreeMap;
use std::sync::Arc;

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RegionSpec {
    mass: f64,
    gravity: Option<[f64; 3]>,
    external_force: Option<[f64; 3]>,
    external_torque: Option<[f64; 3]>,
    com_height: Option<f64>,
    com: Option<[f64; 2]>,
    friction: Option<FrictionSpec>,
    /// `[[x_min, y_min], [x_max, y_max]]`: the clip box of unbounded regions.
    bounding_box: Option<[[f64; 2]; 2]>,
    contacts: Vec<ContactSpec>,
}

/// A wrench-polytope problem (SPEC §4.4).
#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct FwpSpec {
    friction: Option<FrictionSpec>,
    contacts: Vec<ContactSpec>,
    wrenches: Vec<[f64; 6]>,
    centre: Option<String>,
    with_vertices: Option<bool>,
    with_face_form: Option<bool>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct FrictionSpec {
    model: Option<String>,
    edges: Option<usize>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct ContactSpec {
    position: [f64; 3],
    normal: Option<[f64; 3]>,
    mu: f64,
    kind: Option<String>,
    max_normal_force: Option<f64>,
    actuation: Option<ActuationSpec>,
    /// A sole: the world points where the limb touches (each its own friction cone);
    /// `position` is then the point its `jacobian` is of.
    sole: Option<Vec<[f64; 3]>>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct ActuationSpec {
    jacobian: Vec<Vec<f64>>,
    /// 3 × n_l: each joint's angular velocity (world axes) per unit rate; a sole's points
    /// move as `jacobian + angular × (point − position)`.
    angular_jacobian: Option<Vec<Vec<f64>>>,
    gravity_torque: Option<Vec<f64>>,
    torque_max: Vec<f64>,
    torque_min: Option<Vec<f64>>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct KinematicsSpec {
    #[serde(rename = "kind")]
    _kind: String,
    model: String,
    overrides: Option<Overrides>,
    #[serde(default)]
    joint_positions: BTreeMap<String, f64>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct ModelRegionSpec {
    model: String,
    overrides: Option<Overrides>,
    trunk: TrunkSpec,
    payload: Option<PayloadSpec>,
    gravity: Option<[f64; 3]>,
    external_force: Option<[f64; 3]>,
    external_torque: Option<[f64; 3]>,
    friction: Option<FrictionSpec>,
    bounding_box: Option<[[f64; 2]; 2]>,
    contacts: Vec<LimbContactSpec>,
}

/// The stance of a global region or a volume (SPEC §4.6): the model-based keys with a trunk
/// of fixed height and orientation (the method and its settings are the analysis's:
/// [`analysis::global::GlobalSettings`]).
#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct GlobalRegionSpec {
    model: String,
    overrides: Option<Overrides>,
    trunk: GlobalTrunkSpec,
    payload: Option<PayloadSpec>,
    gravity: Option<[f64; 3]>,
    external_force: Option<[f64; 3]>,
    external_torque: Option<[f64; 3]>,
    friction: Option<FrictionSpec>,
    bounding_box: Option<[[f64; 2]; 2]>,
    contacts: Vec<LimbContactSpec>,
    with_samples: Option<bool>,
}

/// The stance of a reachable region: a global region's without what concerns forces
/// (friction, the clip box) or samples.
#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct ReachableSpec {
    model: String,
    overrides: Option<Overrides>,
    trunk: GlobalTrunkSpec,
    payload: Option<PayloadSpec>,
    gravity: Option<[f64; 3]>,
    external_force: Option<[f64; 3]>,
    external_torque: Option<[f64; 3]>,
    contacts: Vec<LimbContactSpec>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct GlobalTrunkSpec {
    /// Trunk height (m); a volume's `heights` replace it (then optional).
    height: Option<f64>,
    rpy: Option<[f64; 3]>,
    /// Trunk xy of the default configuration (SIP's start); default: the footholds' centroid.
    start: Option<[f64; 2]>,
}

/// A reachable region (kinematics only): its default configuration is resolved as a global
/// region's (trunk height, start, contacts, payload).
fn resolve_reachable(
    settings: ReachSettings,
    s: ReachableSpec,
    models: &dyn ModelSource,
) -> Result<ReachableProblem, InputError> {
    let spec = GlobalRegionSpec {
        model: s.model,
        overrides: s.overrides,
        trunk: s.trunk,
        payload: s.payload,
        gravity: s.gravity,
        external_force: s.external_force,
        external_torque: s.external_torque,
        friction: None,
        bounding_box: None,
        contacts: s.contacts,
        with_samples: None,
    };
    let place = GlobalAnalysis {
        kind: RegionKind::Feasible,
        config: RegionConfig::default(),
        method: GlobalMethod::Sip(Default::default()),
        heights: Vec::new(),
    };
    let base = resolve_global(place, spec, models)?.base;
    Ok(ReachableProblem { base, settings })
}

/// A global region's or a volume's analysis, resolved.
struct GlobalAnalysis {
    kind: RegionKind,
    config: RegionConfig,
    method: GlobalMethod,
    heights: Vec<f64>,
}

fn resolve_global(
    a: GlobalAnalysis,
    s: GlobalRegionSpec,
    models: &dyn ModelSource,
) -> Result<GlobalRegionProblem, InputError> {
    let GlobalAnalysis {
        kind,
        config,
        method,
        heights,
    } = a;
    let volume = !heights.is_empty();
    if let Some(p) = s.trunk.start {
        check("trunk.start", &p, &bounds::POSITION)?;
    }
    let height = match (s.trunk.height, volume) {
        (Some(h), _) => {
            check("trunk.height", &[h], &bounds::POSITION)?;
            h
        }
        (None, true) => heights[0],
        (None, false) => {
            return Err(InputError::new(
                "trunk.height",
                "give the trunk height (m); its horizontal position is what varies",
            ))
        }
    };
    for (i, c) in s.contacts.iter().enumerate() {
        check(
            &format!("contacts[{i}].position"),
            &c.position,
            &bounds::POSITION,
        )?;
    }
    let start = match s.trunk.start {
        Some(p) => p,
        None => {
            let k = s.contacts.len().max(1) as f64;
            let sum = s.contacts.iter().fold([0.0, 0.0], |a, c| {
                [a[0] + c.position[0], a[1] + c.position[1]]
            });
            [sum[0] / k, sum[1] / k]
        }
    };
    let local = ModelRegionSpec {
        model: s.model,
        overrides: s.overrides,
        trunk: TrunkSpec {
            position: [start[0], start[1], height],
            rpy: s.trunk.rpy,
        },
        payload: s.payload,
        gravity: s.gravity,
        external_force: s.external_force,
        external_torque: s.external_torque,
        friction: s.friction,
        bounding_box: s.bounding_box,
        contacts: s.contacts,
    };
    let base = resolve_model_region(kind, config, local, models)?;
    Ok(GlobalRegionProblem {
        base,
        method,
        heights,
        with_samples: s.with_samples.unwrap_or(false),
    })
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct TrunkSpec {
    position: [f64; 3],
    rpy: Option<[f64; 3]>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct PayloadSpec {
    mass: f64,
    position: Option<[f64; 3]>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct LimbContactSpec {
    limb: String,
    position: [f64; 3],
    normal: Option<[f64; 3]>,
    mu: f64,
    kind: Option<String>,
    max_normal_force: Option<f64>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct LimitCycleSpec {
    #[serde(rename = "kind")]
    _kind: String,
    stance_times: Vec<f64>,
    parameters: Option<ParametersSpec>,
    /// Also compute the map's Jacobian by central differences with this step.
    fd_epsilon: Option<f64>,
}

fn resolve_limit_cycle(s: LimitCycleSpec) -> Result<LimitCycleProblem, InputError> {
    let p = s
        .parameters
        .unwrap_or_default()
        .resolve()
        .map_err(|e| e.under("parameters"))?;
    crate::cycle::check_stance_times(&p, &s.stance_times, bounds::MAX_CYCLE_WORK)
        .map_err(|(k, m)| InputError::new(k, m))?;
    if let Some(e) = s.fd_epsilon {
        check("fd_epsilon", &[e], &bounds::FD_EPSILON)?;
    }
    Ok(LimitCycleProblem {
        parameters: p,
        stance_times: s.stance_times,
        fd_epsilon: s.fd_epsilon,
    })
}

/// Every kind a problem may have, as a message lists them.
fn kinds() -> String {
    format!(
        "{}, \"kinematics\" or \"limit_cycle\"",
        registry::names().replace(" or ", ", ")
    )
}

/// JSON has no NaN or infinity, but Python's `json.dump` writes them as bare `NaN`,
/// `Infinity` and `-Infinity`. Those tokens (outside strings) are turned into the strings
/// [`NON_FINITE`]`<token>` so that the typed pass can name the field that holds one.
fn quote_non_finite(text: &str) -> Option<String> {
    let mut out = String::with_capacity(text.len() + 16);
    let (mut in_str, mut escaped, mut changed) = (false, false, false);
    let mut rest = text;
    while let Some(ch) = rest.chars().next() {
        if in_str {
            out.push(ch);
            if escaped {
                escaped = false;
            } else if ch == '\\' {
                escaped = true;
            } else if ch == '"' {
                in_str = false;
            }
            rest = &rest[ch.len_utf8()..];
            continue;
        }
        if ch == '"' {
            in_str = true;
        }
        let token = ["-Infinity", "Infinity", "NaN"]
            .into_iter()
            .find(|t| rest.starts_with(t));
        if let Some(t) = token {
            out.push_str(&format!("\"{NON_FINITE}{t}\""));
            rest = &rest[t.len()..];
            changed = true;
        } else {
            out.push(ch);
            rest = &rest[ch.len_utf8()..];
        }
    }
    changed.then_some(out)
}

/// Parses and validates a problem (SPEC §4) with the shipped models only.
pub fn parse(text: &str) -> Result<Problem, InputError> {
    parse_with(text, &ShippedModels)
}

/// Parses and validates a problem (SPEC §4), looking models up in `models`.
pub fn parse_with(text: &str, models: &dyn ModelSource) -> Result<Problem, InputError> {
    let text = text.strip_prefix('\u{feff}').unwrap_or(text);
    let value: serde_json::Value = match serde_json::from_str(text) {
        Ok(v) => v,
        Err(e) => match quote_non_finite(text).and_then(|t| serde_json::from_str(&t).ok()) {
            Some(v) => v,
            None => {
                return Err(InputError::new(
                    "(file)",
                    format!("not valid JSON ({e}); write the problem as one JSON object"),
                ))
            }
        },
    };
    parse_value_with(value, models)
}

/// Validates a problem already parsed into a JSON value (the Python package's dicts); a
/// non-finite number is the string [`NON_FINITE`]`<token>` (`NaN`, `Infinity`, `-Infinity`),
/// so that the error names its field.
pub fn parse_value_with(
    value: serde_json::Value,
    models: &dyn ModelSource,
) -> Result<Problem, InputError> {
    let Some(obj) = value.as_object() else {
        return Err(InputError::new(
            "(file)",
            "the problem must be a JSON object with a \"kind\"",
        ));
    };
    let kind = registry::kind_field(obj, &kinds(), "\"kind\": ")?;
    // The problems that are not an analysis of a stance.
    match kind.as_str() {
        "kinematics" => return resolve_kinematics(typed(value)?, models).map(Problem::Kinematics),
        "limit_cycle" => return resolve_limit_cycle(typed(value)?).map(Problem::LimitCycle),
        _ => {}
    }
    let (k, note) = registry::kind(&kind, EVAL_KINDS)?;
    let has_model = obj.contains_key("model");
    let serde_json::Value::Object(obj) = value else {
        unreachable!("checked above")
    };
    // The analysis's settings, then its stance: each half checked by its own struct.
    let (settings, stance) = registry::split(k, obj);
    match (k.resolve)(settings)? {
        Analysis::Local { kind, config } if has_model => {
            resolve_model_region(kind, config, stance_of(stance, k)?, models)
                .map(Problem::ModelRegion)
        }
        Analysis::Local { kind, config } => {
            resolve(kind, config, stance_of(stance, k)?).map(Problem::Region)
        }
        Analysis::Global {
            kind,
            config,
            method,
        } => {
            let a = GlobalAnalysis {
                kind,
                config,
                method,
                heights: Vec::new(),
            };
            resolve_global(a, stance_of(stance, k)?, models).map(Problem::GlobalRegion)
        }
        Analysis::Volume {
            kind,
            config,
            method,
            heights,
        } => {
            let a = GlobalAnalysis {
                kind,
                config,
                method,
                heights,
            };
            resolve_global(a, stance_of(stance, k)?, models).map(Problem::Volume)
        }
        Analysis::Reachable(settings) => {
            resolve_reachable(settings, stance_of(stance, k)?, models).map(Problem::Reachable)
        }
        Analysis::WrenchPolytope { backend } => resolve_fwp(backend, stance_of(stance, k)?)
            .map(|p| Problem::Fwp(FwpProblem { note, ..p })),
    }
}

/// The stance half of a problem as its struct; an unknown key that another kind takes says so.
fn stance_of<T: serde::de::DeserializeOwned>(
    v: serde_json::Value,
    k: &registry::Kind,
) -> Result<T, InputError> {
    typed(v).map_err(|e| registry::other_kinds(e, k))
}

/// The problems of `eval` that are not analyses of a stance (the registry lists the others).
const EVAL_KINDS: &[&str] = &["kinematics", "limit_cycle"];

fn resolve_kinematics(
    s: KinematicsSpec,
    models: &dyn ModelSource,
) -> Result<KinematicsProblem, InputError> {
    let overrides = s.overrides.unwrap_or_default();
    let model = models.load(&s.model, &overrides)?;
    let mut q: Vec<Vec<f64>> = model.limbs.iter().map(|l| l.default.clone()).collect();
    let names = model.joint_names();
    for (jn, v) in &s.joint_positions {
        let at = format!("joint_positions.{jn}");
        check(&at, &[*v], &bounds::JOINT_POSITION)?;
        let found = model
            .limbs
            .iter()
            .enumerate()
            .find_map(|(li, l)| l.joints.iter().position(|j| &j.name == jn).map(|k| (li, k)));
        let Some((li, k)) = found else {
            return Err(InputError::new(
                at,
                format!(
                    "no limb joint \"{jn}\" in the model{}",
                    did_you_mean(jn, &names)
                ),
            ));
        };
        q[li][k] = *v;
    }
    Ok(KinematicsProblem {
        model: Arc::new(model),
        joint_positions: q,
    })
}

fn resolve_model_region(
    kind: RegionKind,
    config: RegionConfig,
    s: ModelRegionSpec,
    models: &dyn ModelSource,
) -> Result<ModelRegionProblem, InputError> {
    let overrides = s.overrides.unwrap_or_default();
    let model = models.load(&s.model, &overrides)?;
    let common = resolve_common(
        s.gravity,
        s.external_force,
        s.external_torque,
        s.friction,
        s.bounding_box,
        config,
    )?;
    check("trunk.position", &s.trunk.position, &bounds::POSITION)?;
    let rpy = s.trunk.rpy.unwrap_or([0.0; 3]);
    check("trunk.rpy", &rpy, &bounds::ANGLE)?;
    let payload = match s.payload {
        None => None,
        Some(p) => {
            check("payload.mass", &[p.mass], &bounds::PAYLOAD)?;
            let position = p.position.unwrap_or([0.0; 3]);
            check("payload.position", &position, &bounds::POSITION)?;
            Some(Payload {
                mass: p.mass,
                position,
            })
        }
    };
    if s.contacts.is_empty() {
        return Err(InputError::new(
            "contacts",
            "no contacts: give at least one stance limb",
        ));
    }
    let limb_names: Vec<String> = model.limbs.iter().map(|l| l.name.clone()).collect();
    let mut contacts: Vec<LimbContact> = Vec::new();
    for (i, c) in s.contacts.into_iter().enumerate() {
        let at = |k: &str| format!("contacts[{i}].{k}");
        let Some(limb) = model.limb_index(&c.limb) else {
            return Err(InputError::new(
                at("limb"),
                format!(
                    "no limb \"{}\" in model \"{}\"{}; its limbs are {:?}",
                    echo(&c.limb),
                    model.name,
                    did_you_mean(&c.limb, &limb_names),
                    limb_names
                ),
            ));
        };
        if contacts.iter().any(|o| o.limb == limb) {
            return Err(InputError::new(
                at("limb"),
                format!("limb \"{}\" is in contact twice", echo(&c.limb)),
            ));
        }
        let (normal, kind_c) = resolve_contact_common(
            &at,
            c.position,
            c.normal,
            c.mu,
            c.kind.as_deref(),
            c.max_normal_force,
        )?;
        contacts.push(LimbContact {
            limb,
            position: c.position,
            normal,
            mu: c.mu,
            kind: kind_c,
            max_normal_force: c.max_normal_force,
        });
    }
    Ok(ModelRegionProblem {
        kind,
        model: Arc::new(model),
        spec: ModelStanceSpec {
            trunk: TrunkPose {
                position: s.trunk.position,
                rpy,
            },
            contacts,
            payload,
            gravity: common.gravity,
            external_force: common.external_force,
            external_torque: common.external_torque,
            friction: common.friction,
        },
        config: common.config,
    })
}

/// The keys shared by raw and model-based region problems, resolved.
struct Common {
    gravity: Vec3,
    external_force: Vec3,
    external_torque: Vec3,
    friction: FrictionModel,
    config: RegionConfig,
}

#[allow(clippy::too_many_arguments)]
fn resolve_common(
    gravity: Option<[f64; 3]>,
    external_force: Option<[f64; 3]>,
    external_torque: Option<[f64; 3]>,
    friction: Option<FrictionSpec>,
    bounding_box: Option<[[f64; 2]; 2]>,
    mut config: RegionConfig,
) -> Result<Common, InputError> {
    let gravity = gravity.unwrap_or([0.0, 0.0, -STANDARD_GRAVITY]);
    check("gravity", &gravity, &bounds::GRAVITY)?;
    let external_force = external_force.unwrap_or([0.0; 3]);
    check("external_force", &external_force, &bounds::FORCE)?;
    let external_torque = external_torque.unwrap_or([0.0; 3]);
    check("external_torque", &external_torque, &bounds::TORQUE)?;
    if norm3(gravity) == 0.0 && norm3(external_force) == 0.0 {
        return Err(InputError::new(
            "gravity",
            "gravity and external_force are both zero: nothing to balance; give a non-zero gravity",
        ));
    }
    let friction = match friction {
        None => FrictionModel::default(),
        Some(f) => analysis::friction(f.model.as_deref(), f.edges)
            .map_err(|e| InputError::new(format!("friction.{}", e.path), e.message))?,
    };
    if let Some([lo, hi]) = bounding_box {
        check(
            "bounding_box",
            &[lo[0], lo[1], hi[0], hi[1]],
            &bounds::POSITION,
        )?;
        if !(lo[0] < hi[0] && lo[1] < hi[1]) {
            return Err(InputError::new(
                "bounding_box",
                "must be [[x_min, y_min], [x_max, y_max]] with x_min < x_max and y_min < y_max",
            ));
        }
        config.clip_box = Some(ComBox { lo, hi });
    }
    Ok(Common {
        gravity,
        external_force,
        external_torque,
        friction,
        config,
    })
}

/// Checks a contact's position, normal, μ, kind and force cap; returns the unit normal.
fn resolve_contact_common(
    at: &dyn Fn(&str) -> String,
    position: [f64; 3],
    normal: Option<[f64; 3]>,
    mu: f64,
    kind: Option<&str>,
    max_normal_force: Option<f64>,
) -> Result<(Vec3, ContactKind), InputError> {
    check(&at("position"), &position, &bounds::POSITION)?;
    let n = normal.unwrap_or([0.0, 0.0, 1.0]);
    check(&at("normal"), &n, &bounds::NORMAL)?;
    let len = norm3(n);
    if len < 1e-9 {
        return Err(InputError::new(
            at("normal"),
            "is zero; give a vector pointing from the surface into the robot (it is normalised)",
        ));
    }
    check(&at("mu"), &[mu], &bounds::MU)?;
    let ckind = match kind {
        None | Some("unilateral") => ContactKind::Unilateral,
        Some("bilateral") => ContactKind::Bilateral,
        Some(other) => {
            return Err(InputError::new(
                at("kind"),
                format!(
                    "unknown contact kind \"{}\"; use \"unilateral\" or \"bilateral\"",
                    echo(other)
                ),
            ))
        }
    };
    if let Some(f) = max_normal_force {
        check(&at("max_normal_force"), &[f], &bounds::FORCE_CAP)?;
    }
    Ok((scale3(n, 1.0 / len), ckind))
}

fn resolve(
    kind: RegionKind,
    config: RegionConfig,
    s: RegionSpec,
) -> Result<RegionProblem, InputError> {
    check("mass", &[s.mass], &bounds::MASS)?;
    let com_height = s.com_height.unwrap_or(0.0);
    check("com_height", &[com_height], &bounds::POSITION)?;
    if let Some(c) = s.com {
        check("com", &c, &bounds::POSITION)?;
    }
    let common = resolve_common(
        s.gravity,
        s.external_force,
        s.external_torque,
        s.friction,
        s.bounding_box,
        config,
    )?;
    if s.contacts.is_empty() || s.contacts.len() > bounds::MAX_CONTACTS {
        return Err(InputError::new(
            "contacts",
            format!(
                "{} contacts: give 1 to {}",
                s.contacts.len(),
                bounds::MAX_CONTACTS
            ),
        ));
    }
    let (contacts, shared) = raw_contacts(s.contacts, &|c| {
        (c.actuation.is_none() && kind != RegionKind::Friction).then(|| {
            format!(
                "missing: a \"{}\" region needs the limb's jacobian and torque limits",
                kind.name()
            )
        })
    })?;
    Ok(RegionProblem {
        kind,
        stance: Stance {
            mass: s.mass,
            gravity: common.gravity,
            external_force: common.external_force,
            external_torque: common.external_torque,
            com_height,
            friction: common.friction,
            contacts,
            shared,
        },
        config: common.config,
        com: s.com,
    })
}

fn resolve_fwp(backend: Backend, s: FwpSpec) -> Result<FwpProblem, InputError> {
    let common = resolve_common(None, None, None, s.friction, None, RegionConfig::default())?;
    if common.friction == FrictionModel::Cone {
        return Err(InputError::new(
            "friction.model",
            "wrench polytopes need a polyhedral friction model: use \"pyramid_outer\" or \"pyramid_inner\"",
        ));
    }
    if s.contacts.is_empty() || s.contacts.len() > bounds::MAX_FWP_CONTACTS {
        return Err(InputError::new(
            "contacts",
            format!("give 1 to {} contacts", bounds::MAX_FWP_CONTACTS),
        ));
    }
    if let Some(i) = s.contacts.iter().position(|c| c.sole.is_some()) {
        return Err(InputError::new(
            format!("contacts[{i}].sole"),
            "a wrench polytope is built from point contacts: give each sole point as its own contact",
        ));
    }
    let (contacts, _) = raw_contacts(s.contacts, &|c| {
        (c.actuation.is_none() && c.max_normal_force.is_none()).then(|| {
            "missing: a contact needs the limb's actuation (jacobian, torque limits) or a max_normal_force to bound its forces".to_string()
        })
    })?;
    if s.wrenches.len() > bounds::MAX_WRENCHES {
        return Err(InputError::new(
            "wrenches",
            format!(
                "{} wrenches; give at most {}",
                s.wrenches.len(),
                bounds::MAX_WRENCHES
            ),
        ));
    }
    for (i, w) in s.wrenches.iter().enumerate() {
        check(&format!("wrenches[{i}]"), w, &bounds::WRENCH)?;
    }
    let centre = match s.centre.as_deref() {
        None | Some("vertex_mean") => Centre::VertexMean,
        Some("chebyshev") => Centre::Chebyshev,
        Some(other) => {
            return Err(InputError::new(
                "centre",
                format!(
                    "unknown centre \"{}\"; use \"vertex_mean\" or \"chebyshev\"",
                    echo(other)
                ),
            ))
        }
    };
    Ok(FwpProblem {
        contacts,
        friction: common.friction,
        wrenches: s.wrenches,
        settings: RateSettings {
            centre,
            with_face_form: s.with_face_form.unwrap_or(false),
            backend,
        },
        with_vertices: s.with_vertices.unwrap_or(false),
        note: None,
    })
}

/// Raw contacts (SPEC §4.1) checked and resolved; `missing_actuation` says why a contact
/// without `actuation` is not enough (`None`: it is). A contact with a `sole` becomes one
/// contact per sole point, their torques shared.
fn raw_contacts(
    specs: Vec<ContactSpec>,
    missing_actuation: &dyn Fn(&ContactSpec) -> Option<String>,
) -> Result<(Vec<Contact>, Vec<SharedActuation>), InputError> {
    let mut contacts = Vec::with_capacity(specs.len());
    let mut shared = Vec::new();
    for (i, c) in specs.into_iter().enumerate() {
        let at = |k: &str| format!("contacts[{i}].{k}");
        let (normal, ckind) = resolve_contact_common(
            &at,
            c.position,
            c.normal,
            c.mu,
            c.kind.as_deref(),
            c.max_normal_force,
        )?;
        if let Some(why) = missing_actuation(&c) {
            return Err(InputError::new(at("actuation"), why));
        }
        let angular = c
            .actuation
            .as_ref()
            .and_then(|a| a.angular_jacobian.clone());
        let actuation = match c.actuation {
            None => None,
            Some(a) => Some(resolve_actuation(&at("actuation"), a)?),
        };
        let point = |position: [f64; 3], actuation: Option<LegActuation>| Contact {
            position,
            normal,
            mu: c.mu,
            kind: ckind,
            max_normal_force: c.max_normal_force,
            actuation,
        };
        let Some(sole) = c.sole else {
            contacts.push(point(c.position, actuation));
            continue;
        };
        if sole.is_empty() || sole.len() > bounds::MAX_SOLE_POINTS {
            return Err(InputError::new(
                at("sole"),
                format!(
                    "{} points: give 1 to {}",
                    sole.len(),
                    bounds::MAX_SOLE_POINTS
                ),
            ));
        }
        for (k, p) in sole.iter().enumerate() {
            check(&format!("{}[{k}]", at("sole")), p, &bounds::POSITION)?;
        }
        if contacts.len() + sole.len() > bounds::MAX_CONTACTS {
            return Err(InputError::new(
                at("sole"),
                format!(
                    "the sole points make more than {} contacts",
                    bounds::MAX_CONTACTS
                ),
            ));
        }
        let first = contacts.len();
        contacts.extend(sole.iter().map(|p| point(*p, None)));
        let Some(a) = actuation else {
            continue;
        };
        let Some(w) = angular else {
            return Err(InputError::new(
                at("actuation.angular_jacobian"),
                "missing: a sole's points move with the foot's rotation; give the 3 × n_l angular Jacobian",
            ));
        };
        let n = a.columns.len();
        if w.len() != 3 || w.iter().any(|r| r.len() != n) {
            return Err(InputError::new(
                at("actuation.angular_jacobian"),
                format!("give 3 rows of {n} columns, like the jacobian"),
            ));
        }
        for (r, row) in w.iter().enumerate() {
            check(
                &format!("{}[{r}]", at("actuation.angular_jacobian")),
                row,
                &bounds::JACOBIAN,
            )?;
        }
        let angular: Vec<Vec3> = (0..n).map(|j| [w[0][j], w[1][j], w[2][j]]).collect();
        shared.push(SharedActuation::at_points(
            &a,
            &angular,
            c.position,
            &sole,
            (first..contacts.len()).collect(),
        ));
    }
    Ok((contacts, shared))
}

fn resolve_actuation(at: &str, a: ActuationSpec) -> Result<LegActuation, InputError> {
    let p = |k: &str| format!("{at}.{k}");
    if a.jacobian.len() != 3 {
        return Err(InputError::new(
            p("jacobian"),
            format!(
                "has {} rows; it must have 3 rows (x, y, z) of n_l columns",
                a.jacobian.len()
            ),
        ));
    }
    let nl = a.jacobian[0].len();
    if nl == 0 || a.jacobian.iter().any(|r| r.len() != nl) {
        return Err(InputError::new(
            p("jacobian"),
            "rows must all have the same, non-zero length n_l (one column per joint)",
        ));
    }
    if nl > bounds::MAX_LIMB_DOF {
        return Err(InputError::new(
            p("jacobian"),
            format!(
                "{nl} columns; a limb has at most {} joints",
                bounds::MAX_LIMB_DOF
            ),
        ));
    }
    for (r, row) in a.jacobian.iter().enumerate() {
        check(&format!("{}[{r}]", p("jacobian")), row, &bounds::JACOBIAN)?;
    }
    let len_ok = |name: &str, v: &[f64]| -> Result<(), InputError> {
        if v.len() != nl {
            return Err(InputError::new(
                p(name),
                format!(
                    "has {} entries; the jacobian has {nl} columns, so give {nl}",
                    v.len()
                ),
            ));
        }
        check(&p(name), v, &bounds::TORQUE)
    };
    let gravity_torque = a.gravity_torque.unwrap_or_else(|| vec![0.0; nl]);
    len_ok("gravity_torque", &gravity_torque)?;
    len_ok("torque_max", &a.torque_max)?;
    let torque_min = a
        .torque_min
        .unwrap_or_else(|| a.torque_max.iter().map(|t| -t).collect());
    len_ok("torque_min", &torque_min)?;
    for j in 0..nl {
        if torque_min[j] > a.torque_max[j] {
            return Err(InputError::new(
                format!("{at}.torque_min[{j}]"),
                format!(
                    "{} exceeds torque_max[{j}] = {}; torque_min must not exceed torque_max",
                    torque_min[j], a.torque_max[j]
                ),
            ));
        }
    }
    let columns = (0..nl)
        .map(|j| [a.jacobian[0][j], a.jacobian[1][j], a.jacobian[2][j]])
        .collect();
    Ok(LegActuation {
        columns,
        gravity_torque,
        torque_max: a.torque_max,
        torque_min,
    })
}
