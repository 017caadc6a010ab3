//! `legfeas._legfeas` — the native module of the `legfeas` Python package.
//!
//! Thin over the engine: every problem is validated by the `eval` contract's parser
//! ([`legfeas::eval::parse_value_with`], the same keys, defaults, bounds and error paths as
//! `legfeas eval`), every number is computed by the analyses the CLI runs. What is here is
//! conversion (Python objects ↔ JSON values, numpy arrays), the objects that keep a
//! validated stance or a computed region for later questions, and the batch forms (through
//! `legfeas::exec::batch`, the engine's one batch path, with the GIL released). The friendly signatures and docstrings are in `legfeas/*.py`.

use legfeas::analysis::{ik_failure, InputError, ModelSource};
use legfeas::app::{self, models::ImportRequest, RunOptions};
use legfeas::bounds;
use legfeas::eval::{self, Problem, NON_FINITE};
use legfeas::exec::batch::{self, BatchError};
use legfeas::exec::{Counts, ExecError, Progress};
use legfeas::feasibility::{
    compute_region, Backend, RegionConfig, RegionKind, RegionOutcome, RegionWorkspace,
    Stance as CoreStance,
};
use legfeas::io::FileModels;
use legfeas::robot::stance::{build_stance, ModelStance, ModelStanceSpec, StanceOutcome};
use legfeas::robot::{ModelDescription, Overrides, RobotModel};
use legfeas::wrench::{factor_from_vertices, Wrench};
use numpy::ndarray::Array2;
use numpy::{IntoPyArray, PyArray1, PyArray2, PyReadonlyArray1, PyReadonlyArray2};
use pyo3::exceptions::{PyKeyboardInterrupt, PyValueError};
use pyo3::prelude::*;
use pyo3::types::{PyBool, PyDict, PyFloat, PyInt, PyList, PyString, PyTuple};
use serde_json::{Map, Value};
use std::path::PathBuf;
use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
use std::sync::{Arc, Mutex};

/// The model name that problems built by a [`Robot`] give: resolved to that robot.
const SELF_MODEL: &str = "<robot>";
/// Deepest nesting of a Python value turned into JSON (a self-containing list stops here).
const MAX_DEPTH: usize = 32;
/// Longest model name or path `Robot.load` takes (bytes).
const MAX_PATH_BYTES: usize = 4096;

// ---------------------------------------------------------------------------------------
// Errors

/// Raises `legfeas.InputError` (a `ValueError`): bad input, with the key path and the fix.
fn input_error(py: Python<'_>, message: String) -> PyErr {
    match py
        .import("legfeas._errors")
        .and_then(|m| m.getattr("InputError"))
    {
        Ok(cls) => PyErr::from_type(cls.cast_into().expect("a type"), message),
        Err(_) => PyValueError::new_err(message),
    }
}

/// Raises `legfeas.Error`: a failure that is not bad input (a file that cannot be written).
fn run_error(py: Python<'_>, message: String) -> PyErr {
    match py
        .import("legfeas._errors")
        .and_then(|m| m.getattr("Error"))
    {
        Ok(cls) => PyErr::from_type(cls.cast_into().expect("a type"), message),
        Err(_) => pyo3::exceptions::PyRuntimeError::new_err(message),
    }
}

fn app_error(py: Python<'_>, e: app::Error) -> PyErr {
    match e {
        app::Error::Store(_) | app::Error::Exec(_) => run_error(py, e.to_string()),
        other => input_error(py, other.to_string()),
    }
}

/// An eval-parser error, its path renamed to the Python argument that holds the value:
/// `contacts[i]` → `feet.<limb>` for stances built from a `feet` dict.
fn problem_error(py: Python<'_>, e: InputError, feet: &[String]) -> PyErr {
    let mut path = e.path.clone();
    if let Some(rest) = path.strip_prefix("contacts[") {
        if let Some((i, tail)) = rest.split_once(']') {
            if let Some(limb) = i.parse::<usize>().ok().and_then(|i| feet.get(i)) {
                path = format!("feet.{limb}{tail}");
            }
        }
    }
    input_error(py, format!("{path}: {}", e.message))
}

// ---------------------------------------------------------------------------------------
// Python objects ↔ JSON values

/// A Python value as JSON: dicts (string keys), lists, tuples, numpy arrays and scalars,
/// numbers, strings, booleans, `None`. A non-finite float becomes the parser's marked
/// string, so that the error names its key.
fn to_value(obj: &Bound<'_, PyAny>, depth: usize) -> PyResult<Value> {
    let py = obj.py();
    if depth > MAX_DEPTH {
        return Err(input_error(
            py,
            format!("(problem): nested deeper than {MAX_DEPTH} levels"),
        ));
    }
    if obj.is_none() {
        return Ok(Value::Null);
    }
    if obj.is_instance_of::<PyBool>() {
        return Ok(Value::Bool(obj.extract()?));
    }
    if obj.is_instance_of::<PyInt>() {
        if let Ok(i) = obj.extract::<i64>() {
            return Ok(Value::from(i));
        }
        if let Ok(u) = obj.extract::<u64>() {
            return Ok(Value::from(u));
        }
        return Ok(float_value(obj.extract::<f64>()?));
    }
    if obj.is_instance_of::<PyFloat>() {
        return Ok(float_value(obj.extract()?));
    }
    if let Ok(s) = obj.cast::<PyString>() {
        return Ok(Value::String(s.extract::<String>()?));
    }
    if let Ok(d) = obj.cast::<PyDict>() {
        let mut m = Map::new();
        for (k, v) in d.iter() {
            let Ok(k) = k.cast::<PyString>() else {
                return Err(input_error(
                    py,
                    format!("(problem): the key {} is not a string", k.repr()?),
                ));
            };
            m.insert(k.extract::<String>()?, to_value(&v, depth + 1)?);
        }
        return Ok(Value::Object(m));
    }
    if obj.is_instance_of::<PyList>() || obj.is_instance_of::<PyTuple>() {
        let mut out = Vec::new();
        for item in obj.try_iter()? {
            out.push(to_value(&item?, depth + 1)?);
        }
        return Ok(Value::Array(out));
    }
    // numpy arrays and scalars (and anything else with the method).
    if obj.hasattr("tolist")? {
        return to_value(&obj.call_method0("tolist")?, depth + 1);
    }
    Err(input_error(
        py,
        format!(
            "(problem): a {} cannot be a problem value; give numbers, strings, lists or dicts",
            obj.get_type().name()?
        ),
    ))
}

fn float_value(x: f64) -> Value {
    match serde_json::Number::from_f64(x) {
        Some(n) => Value::Number(n),
        None => {
            let token = if x.is_nan() {
                "NaN"
            } else if x > 0.0 {
                "Infinity"
            } else {
                "-Infinity"
            };
            Value::String(format!("{NON_FINITE}{token}"))
        }
    }
}

/// A JSON value as Python objects (dicts, lists, floats, ints, strings, booleans, `None`).
fn to_py<'py>(py: Python<'py>, v: &Value) -> PyResult<Bound<'py, PyAny>> {
    Ok(match v {
        Value::Null => py.None().into_bound(py),
        Value::Bool(b) => PyBool::new(py, *b).to_owned().into_any(),
        Value::Number(n) => match (n.as_i64(), n.as_u64()) {
            (Some(i), _) => i.into_pyobject(py)?.into_any(),
            (None, Some(u)) => u.into_pyobject(py)?.into_any(),
            _ => n.as_f64().unwrap_or(f64::NAN).into_pyobject(py)?.into_any(),
        },
        Value::String(s) => PyString::new(py, s).into_any(),
        Value::Array(a) => {
            let items: Vec<Bound<'py, PyAny>> =
                a.iter().map(|x| to_py(py, x)).collect::<PyResult<_>>()?;
            PyList::new(py, items)?.into_any()
        }
        Value::Object(m) => {
            let d = PyDict::new(py);
            for (k, x) in m {
                d.set_item(k, to_py(py, x)?)?;
            }
            d.into_any()
        }
    })
}

fn matrix<'py>(py: Python<'py>, rows: &[[f64; 2]]) -> Bound<'py, PyArray2<f64>> {
    let flat: Vec<f64> = rows.iter().flatten().copied().collect();
    Array2::from_shape_vec((rows.len(), 2), flat)
        .expect("n × 2")
        .into_pyarray(py)
}

/// Rows of an `n × k` float64 array (C order or not).
fn rows_of<const K: usize>(a: &PyReadonlyArray2<'_, f64>, name: &str) -> PyResult<Vec<[f64; K]>> {
    let v = a.as_array();
    if v.ncols() != K {
        return Err(input_error(
            a.py(),
            format!("{name}: an N × {K} array is needed, got N × {}", v.ncols()),
        ));
    }
    Ok(v.rows()
        .into_iter()
        .map(|r| std::array::from_fn(|k| r[k]))
        .collect())
}

// ---------------------------------------------------------------------------------------
// Robots

/// A robot model: a shipped name, a model folder or `model.toml`, or a bare URDF / MJCF
/// (imported in memory, as `legfeas model import` would), with design overrides.
#[pyclass(frozen, module = "legfeas")]
pub struct Robot {
    description: Arc<ModelDescription>,
    model: Arc<RobotModel>,
    /// What `load` was given.
    source: String,
    /// The overrides as given to `with_overrides` (`{}` without).
    overrides_given: Value,
}

/// Model names resolved by a robot: [`SELF_MODEL`] is the robot (overrides in the problem
/// are applied to its description), anything else as `legfeas eval` resolves it.
struct RobotSource<'a> {
    robot: Option<&'a Robot>,
    files: FileModels,
}

impl ModelSource for RobotSource<'_> {
    fn describe(&self, name: &str) -> Result<ModelDescription, InputError> {
        match self.robot {
            Some(r) if name == SELF_MODEL => Ok((*r.description).clone()),
            _ => self.files.describe(name),
        }
    }
    fn load(&self, name: &str, overrides: &Overrides) -> Result<RobotModel, InputError> {
        match self.robot {
            Some(r) if name == SELF_MODEL && overrides.is_empty() => Ok((*r.model).clone()),
            _ => self
                .describe(name)?
                .build(overrides)
                .map_err(legfeas::analysis::model_error),
        }
    }
}

fn cwd_models() -> FileModels {
    FileModels {
        base: PathBuf::from("."),
    }
}

impl Robot {
    fn source(&self) -> RobotSource<'_> {
        RobotSource {
            robot: Some(self),
            files: cwd_models(),
        }
    }

    /// A problem with this robot as its model.
    fn problem(
        &self,
        py: Python<'_>,
        mut v: Map<String, Value>,
        feet: &[String],
    ) -> PyResult<Problem> {
        v.insert("model".into(), Value::String(SELF_MODEL.into()));
        eval::parse_value_with(Value::Object(v), &self.source())
            .map_err(|e| problem_error(py, e, feet))
    }

    /// A problem dict (built by `legfeas._model_problem`) with this robot as its model;
    /// `feet` names its contacts, in order, for the error paths.
    fn problem_of(
        &self,
        py: Python<'_>,
        problem: &Bound<'_, PyDict>,
        feet: &[String],
    ) -> PyResult<Problem> {
        let Value::Object(v) = to_value(problem, 0)? else {
            unreachable!("a dict")
        };
        self.problem(py, v, feet)
    }

    /// A model-region problem dict, validated.
    fn model_region(
        &self,
        py: Python<'_>,
        problem: &Bound<'_, PyDict>,
        feet: &[String],
    ) -> PyResult<legfeas::eval::ModelRegionProblem> {
        match self.problem_of(py, problem, feet)? {
            Problem::ModelRegion(p) => Ok(p),
            _ => Err(input_error(
                py,
                "kind: a stance is a friction, actuation or feasible problem".into(),
            )),
        }
    }
}

/// The robot of `description` with `overrides` (`given`: the same as the user wrote them).
fn robot_of(
    description: ModelDescription,
    overrides: &Overrides,
    given: Value,
    source: String,
) -> Result<Robot, app::Error> {
    let model = description.build(overrides)?;
    Ok(Robot {
        description: Arc::new(description),
        model: Arc::new(model),
        source,
        overrides_given: given,
    })
}

#[pymethods]
impl Robot {
    /// `Robot.load(source, srdf=None, name=None)`: see `legfeas.Robot.load`.
    #[staticmethod]
    #[pyo3(signature = (source, srdf=None, name=None))]
    fn load(
        py: Python<'_>,
        source: &str,
        srdf: Option<PathBuf>,
        name: Option<String>,
    ) -> PyResult<Robot> {
        if source.len() > MAX_PATH_BYTES {
            return Err(input_error(
                py,
                format!(
                    "source: {} bytes; give a model name or a path of at most {MAX_PATH_BYTES}",
                    source.len()
                ),
            ));
        }
        let lower = source.to_ascii_lowercase();
        let bare = lower.ends_with(".urdf") || lower.ends_with(".xml");
        if !bare && (srdf.is_some() || name.is_some()) {
            return Err(input_error(
                py,
                "srdf, name: only for a bare URDF or MJCF (a model folder has its model.toml)"
                    .into(),
            ));
        }
        let robot = py.detach(|| {
            if bare {
                let d = app::models::decide_import(&ImportRequest {
                    description: PathBuf::from(source),
                    srdf,
                    name,
                    out: PathBuf::from("."),
                })?;
                robot_of(
                    d.description,
                    &Overrides::default(),
                    Value::Object(Map::new()),
                    source.to_string(),
                )
            } else {
                let desc = cwd_models()
                    .describe(source)
                    .map_err(|error| app::Error::Problem {
                        file: "Robot.load".into(),
                        error,
                    })?;
                robot_of(
                    desc,
                    &Overrides::default(),
                    Value::Object(Map::new()),
                    source.to_string(),
                )
            }
        });
        robot.map_err(|e| app_error(py, e))
    }

    /// The robot with design overrides (the keys of a job's `[model.overrides]`), replacing
    /// any it had.
    fn with_overrides(&self, py: Python<'_>, overrides: &Bound<'_, PyAny>) -> PyResult<Robot> {
        let v = to_value(overrides, 0)?;
        let o: Overrides = eval::typed(v.clone()).map_err(|e| {
            let e = if e.path == "(file)" {
                InputError::new("", e.message)
            } else {
                e
            };
            let e = e.under("overrides");
            input_error(py, format!("{}: {}", e.path, e.message))
        })?;
        robot_of((*self.description).clone(), &o, v, self.source.clone())
            .map_err(|e| app_error(py, e))
    }

    #[getter]
    fn name(&self) -> String {
        self.model.name.clone()
    }
    #[getter]
    fn source_path(&self) -> String {
        self.source.clone()
    }
    /// Total mass (kg).
    #[getter]
    fn mass(&self) -> f64 {
        self.model.mass()
    }
    #[getter]
    fn limbs(&self) -> Vec<String> {
        self.model.limbs.iter().map(|l| l.name.clone()).collect()
    }
    #[getter]
    fn joints(&self) -> Vec<String> {
        self.model.joint_names()
    }
    #[getter]
    fn trunk_link(&self) -> String {
        self.model.trunk_link.clone()
    }
    #[getter]
    fn torque_source(&self) -> String {
        self.model.torque_source.clone()
    }
    /// The overrides in force, as a dict.
    #[getter]
    fn overrides<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        to_py(py, &self.overrides_given)
    }
    /// Per limb: its joints (chain order), foot link, default joint positions, sole points.
    #[getter]
    fn limb_info<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        let d = PyDict::new(py);
        for l in &self.model.limbs {
            let e = PyDict::new(py);
            e.set_item("joints", l.joint_names())?;
            e.set_item("foot_link", &l.foot_link)?;
            e.set_item("default", PyArray1::from_slice(py, &l.default))?;
            e.set_item("sole", l.sole.as_ref().map(|s| matrix(py, &s.points())))?;
            d.set_item(&l.name, e)?;
        }
        Ok(d)
    }
    /// Per joint: position limits (rad or m), torque limits (N·m or N), limb.
    #[getter]
    fn limits<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        let d = PyDict::new(py);
        for l in &self.model.limbs {
            for j in &l.joints {
                let e = PyDict::new(py);
                e.set_item("limb", &l.name)?;
                e.set_item("lower", j.lower)?;
                e.set_item("upper", j.upper)?;
                e.set_item("torque_min", j.torque_min)?;
                e.set_item("torque_max", j.torque_max)?;
                d.set_item(&j.name, e)?;
            }
        }
        Ok(d)
    }

    /// The `legfeas eval` kinematics answer at joint positions (dict joint → value).
    #[pyo3(signature = (joint_positions=None))]
    fn _kinematics<'py>(
        &self,
        py: Python<'py>,
        joint_positions: Option<&Bound<'py, PyAny>>,
    ) -> PyResult<Bound<'py, PyAny>> {
        let mut v = Map::new();
        v.insert("kind".into(), Value::String("kinematics".into()));
        if let Some(q) = joint_positions {
            v.insert("joint_positions".into(), to_value(q, 0)?);
        }
        let p = self.problem(py, v, &[])?;
        solve_to_py(py, &p)
    }

    /// A stance from a model-region problem dict; see `legfeas.Robot.stance`.
    fn _stance(
        &self,
        py: Python<'_>,
        problem: &Bound<'_, PyDict>,
        feet: Vec<String>,
    ) -> PyResult<Stance> {
        let p = self.model_region(py, problem, &feet)?;
        Ok(py.detach(|| Stance::of_model(p.model, p.spec, p.config)))
    }

    /// N stances that differ in trunk position, orientation and/or payload mass; see
    /// `legfeas.Robot.stances`.
    #[pyo3(signature = (problem, feet, positions, rpys, payloads))]
    fn _stances(
        &self,
        py: Python<'_>,
        problem: &Bound<'_, PyDict>,
        feet: Vec<String>,
        positions: Option<PyReadonlyArray2<'_, f64>>,
        rpys: Option<PyReadonlyArray2<'_, f64>>,
        payloads: Option<PyReadonlyArray1<'_, f64>>,
    ) -> PyResult<Vec<Stance>> {
        let p = self.model_region(py, problem, &feet)?;
        let positions = positions
            .map(|a| rows_of::<3>(&a, "trunk_positions"))
            .transpose()?;
        let rpys = rpys.map(|a| rows_of::<3>(&a, "trunk_rpys")).transpose()?;
        let payloads = payloads.map(|a| a.as_array().to_vec());
        let lens: Vec<(usize, &str)> = [
            positions.as_ref().map(|v| (v.len(), "trunk_positions")),
            rpys.as_ref().map(|v| (v.len(), "trunk_rpys")),
            payloads.as_ref().map(|v| (v.len(), "payloads")),
        ]
        .into_iter()
        .flatten()
        .collect();
        let n = lens.first().map_or(1, |l| l.0);
        if let Some((m, k)) = lens.iter().find(|l| l.0 != n) {
            return Err(input_error(
                py,
                format!(
                    "{k}: {m} rows, but {} has {n}; give the same N to each",
                    lens[0].1
                ),
            ));
        }
        let what = lens.first().map_or("trunk_positions", |l| l.1);
        batch::check(what, n, 0).map_err(|e| batch_error(py, e))?;
        let check = |k: &str, xs: &[f64], r: &bounds::Range| {
            legfeas::analysis::check(k, xs, r).map_err(|e| input_error(py, e.to_string()))
        };
        for i in 0..n {
            if let Some(v) = &positions {
                check(&format!("trunk_positions[{i}]"), &v[i], &bounds::POSITION)?;
            }
            if let Some(v) = &rpys {
                check(&format!("trunk_rpys[{i}]"), &v[i], &bounds::ANGLE)?;
            }
            if let Some(v) = &payloads {
                check(&format!("payloads[{i}]"), &[v[i]], &bounds::PAYLOAD)?;
                if p.spec.payload.is_none() && v[i] != 0.0 {
                    return Err(input_error(py, "payloads: give payload={\"mass\": …, \"position\": [x, y, z]} (the trunk-frame point the masses sit at) along with payloads".into()));
                }
            }
        }
        let items: Vec<usize> = (0..n).collect();
        let stances = py.detach(|| {
            batch::map(
                what,
                &items,
                0,
                || (),
                |_, &i| {
                    let mut spec = p.spec.clone();
                    if let Some(v) = &positions {
                        spec.trunk.position = v[i];
                    }
                    if let Some(v) = &rpys {
                        spec.trunk.rpy = v[i];
                    }
                    if let (Some(v), Some(pl)) = (&payloads, spec.payload.as_mut()) {
                        pl.mass = v[i];
                    }
                    Stance::of_model(p.model.clone(), spec, p.config)
                },
            )
        });
        stances.map_err(|e| batch_error(py, e))
    }

    /// An `eval` problem whose `model` is this robot (global regions, volumes, reachable
    /// regions): the answer as a dict.
    fn _eval<'py>(
        &self,
        py: Python<'py>,
        problem: &Bound<'py, PyDict>,
        feet: Vec<String>,
    ) -> PyResult<Bound<'py, PyAny>> {
        let p = self.problem_of(py, problem, &feet)?;
        solve_to_py(py, &p)
    }

    fn __repr__(&self) -> String {
        format!(
            "Robot({:?}: {} limbs, {} joints, {:.3} kg{})",
            self.model.name,
            self.model.limbs.len(),
            self.model.joint_names().len(),
            self.model.mass(),
            if self
                .overrides_given
                .as_object()
                .is_none_or(|o| o.is_empty())
            {
                ""
            } else {
                ", with overrides"
            }
        )
    }
}

fn solve_to_py<'py>(py: Python<'py>, p: &Problem) -> PyResult<Bound<'py, PyAny>> {
    let out = py.detach(|| {
        let mut ws = eval::Workspace::default();
        eval::to_json(&eval::solve(p, &mut ws))
    });
    to_py(py, &out)
}

// ---------------------------------------------------------------------------------------
// Stances and regions

#[allow(clippy::large_enum_variant)] // behind an Arc, one per stance
enum Inner {
    Model {
        model: Arc<RobotModel>,
        spec: ModelStanceSpec,
        config: RegionConfig,
        /// The stance, or the IK failure's status and detail.
        built: Result<ModelStance, (String, String)>,
    },
    Raw {
        stance: CoreStance,
        config: RegionConfig,
        com: Option<[f64; 2]>,
        /// Some contact has no actuation: only the friction region is defined.
        friction_only: bool,
    },
}

/// A validated stance: the contacts, their friction and actuation, the mass and what it
/// balances; on a model, the IK solution (or why there is none).
#[pyclass(frozen, from_py_object, module = "legfeas")]
#[derive(Clone)]
pub struct Stance {
    inner: Arc<Inner>,
}

impl Stance {
    fn of_model(model: Arc<RobotModel>, spec: ModelStanceSpec, config: RegionConfig) -> Stance {
        let built = match build_stance(&model, &spec) {
            StanceOutcome::Ready(ms) => Ok(ms),
            StanceOutcome::IkFailed { ik, .. } => {
                let row = ik_failure(&model, &spec, &ik);
                Err((row.status, row.detail.unwrap_or_default()))
            }
        };
        Stance {
            inner: Arc::new(Inner::Model {
                model,
                spec,
                config,
                built,
            }),
        }
    }

    /// A raw stance without actuation has only a friction region.
    fn check_kind(&self, py: Python<'_>, kind: RegionKind) -> PyResult<()> {
        match &*self.inner {
            Inner::Raw { friction_only: true, .. } if kind != RegionKind::Friction => Err(input_error(
                py,
                format!("kind: \"{}\" needs every contact's actuation (jacobian, torque limits); this raw stance has a contact without one: ask for \"friction\"", kind.name()),
            )),
            _ => Ok(()),
        }
    }

    fn core(&self) -> Option<&CoreStance> {
        match &*self.inner {
            Inner::Model { built: Ok(ms), .. } => Some(&ms.stance),
            Inner::Raw { stance, .. } => Some(stance),
            _ => None,
        }
    }

    fn region(&self, kind: RegionKind, ws: &mut RegionWorkspace) -> Region {
        let (outcome, status, detail, com, backend) = match &*self.inner {
            Inner::Model {
                built: Err((s, d)),
                config,
                ..
            } => (None, s.clone(), Some(d.clone()), None, config.backend),
            Inner::Model {
                built: Ok(ms),
                config,
                ..
            } => {
                let o = compute_region(&ms.stance, kind, config, ws);
                let s = o.status.name().to_string();
                (
                    Some(o),
                    s,
                    None,
                    Some([ms.com[0], ms.com[1]]),
                    config.backend,
                )
            }
            Inner::Raw {
                stance,
                config,
                com,
                ..
            } => {
                let o = compute_region(stance, kind, config, ws);
                let s = o.status.name().to_string();
                (Some(o), s, None, *com, config.backend)
            }
        };
        Region {
            kind: kind.name().to_string(),
            status,
            detail,
            outcome,
            com,
            backend,
        }
    }
}

#[pymethods]
impl Stance {
    /// `ok`, or the IK failure (`ik_unreachable`, `ik_joint_limit`): no region then.
    #[getter]
    fn status(&self) -> String {
        match &*self.inner {
            Inner::Model {
                built: Err((s, _)), ..
            } => s.clone(),
            _ => "ok".into(),
        }
    }
    /// What failed (`limb: status (joint)`), or `None`.
    #[getter]
    fn detail(&self) -> Option<String> {
        match &*self.inner {
            Inner::Model {
                built: Err((_, d)), ..
            } => Some(d.clone()),
            _ => None,
        }
    }
    /// Total mass balanced (kg): robot and payload.
    #[getter]
    fn mass(&self) -> Option<f64> {
        self.core().map(|s| s.mass)
    }
    /// Whole-body CoM (world, m), payload included; `None` without a model or IK.
    #[getter]
    fn com<'py>(&self, py: Python<'py>) -> Option<Bound<'py, PyArray1<f64>>> {
        match &*self.inner {
            Inner::Model { built: Ok(ms), .. } => Some(PyArray1::from_slice(py, &ms.com)),
            _ => None,
        }
    }
    /// Contact points (world, m), one row per contact (a sole: one per corner).
    #[getter]
    fn contacts<'py>(&self, py: Python<'py>) -> Option<Bound<'py, PyArray2<f64>>> {
        self.core().map(|s| {
            let flat: Vec<f64> = s.contacts.iter().flat_map(|c| c.position).collect();
            Array2::from_shape_vec((s.contacts.len(), 3), flat)
                .expect("n × 3")
                .into_pyarray(py)
        })
    }
    /// Per limb: its joint positions (chain order): IK's for the stance limbs, the
    /// default pose for the others.
    #[getter]
    fn joint_positions<'py>(&self, py: Python<'py>) -> PyResult<Option<Bound<'py, PyDict>>> {
        let Inner::Model {
            model,
            built: Ok(ms),
            ..
        } = &*self.inner
        else {
            return Ok(None);
        };
        let d = PyDict::new(py);
        for (l, q) in model.limbs.iter().zip(&ms.joint_positions) {
            d.set_item(&l.name, PyArray1::from_slice(py, q))?;
        }
        Ok(Some(d))
    }
    fn __repr__(&self) -> String {
        match &*self.inner {
            Inner::Model {
                model, spec, built, ..
            } => format!(
                "Stance({:?}, {} limbs, trunk {:?}, {})",
                model.name,
                spec.contacts.len(),
                spec.trunk.position,
                match built {
                    Ok(_) => "ok".to_string(),
                    Err((s, d)) => format!("{s}: {d}"),
                }
            ),
            Inner::Raw { stance, .. } => {
                format!(
                    "Stance(raw, {} contacts, {} kg)",
                    stance.contacts.len(),
                    stance.mass
                )
            }
        }
    }
}

/// A CoM region (friction, actuation or feasible) of a stance.
#[pyclass(frozen, module = "legfeas")]
pub struct Region {
    kind: String,
    status: String,
    detail: Option<String>,
    outcome: Option<RegionOutcome>,
    com: Option<[f64; 2]>,
    backend: Backend,
}

fn region_kind(py: Python<'_>, kind: &str) -> PyResult<RegionKind> {
    match kind {
        "feasible" => Ok(RegionKind::Feasible),
        "friction" => Ok(RegionKind::Friction),
        "actuation" => Ok(RegionKind::Actuation),
        other => Err(input_error(
            py,
            format!(
                "kind: \"{}\" is not a region; use \"feasible\", \"friction\" or \"actuation\"",
                bounds::echo(other)
            ),
        )),
    }
}

impl Region {
    fn polygon(&self) -> Option<&legfeas::geometry::ConvexPolygon> {
        self.outcome.as_ref().map(|o| &o.polygon)
    }
}

#[pymethods]
impl Region {
    /// `feasible`, `friction`, `actuation`, or what made a polygon region
    /// (`global_feasible`, `reachable`, …).
    #[getter]
    fn kind(&self) -> String {
        self.kind.clone()
    }
    /// `ok`, `degenerate`, `empty`, `unbounded` (clipped to the box), `max_solves`,
    /// `solver_error`, or the stance's IK failure.
    #[getter]
    fn status(&self) -> String {
        self.status.clone()
    }
    #[getter]
    fn detail(&self) -> Option<String> {
        self.detail.clone()
    }
    /// The inner polygon (CoM x, y in m, world), counter-clockwise, n × 2 float64.
    #[getter]
    fn vertices<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray2<f64>> {
        matrix(py, self.polygon().map_or(&[][..], |p| p.vertices()))
    }
    /// The outer polygon of the projection (empty when not bounded).
    #[getter]
    fn outer_vertices<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray2<f64>> {
        matrix(
            py,
            self.outcome
                .as_ref()
                .map_or(&[][..], |o| o.outer.vertices()),
        )
    }
    /// Area of the inner polygon (m²); 0 without one.
    #[getter]
    fn area(&self) -> f64 {
        self.outcome.as_ref().map_or(0.0, |o| o.area)
    }
    #[getter]
    fn outer_area(&self) -> f64 {
        self.outcome.as_ref().map_or(0.0, |o| o.outer_area)
    }
    /// LP/SOCP solves spent.
    #[getter]
    fn solves(&self) -> usize {
        self.outcome.as_ref().map_or(0, |o| o.solves)
    }
    /// Recession directions (unit, CCW) of an unbounded region, k × 2.
    #[getter]
    fn rays<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray2<f64>> {
        matrix(py, self.outcome.as_ref().map_or(&[][..], |o| &o.rays))
    }
    /// The stance's CoM (x, y) when it is known (a model stance, a raw one given `com`).
    #[getter]
    fn com<'py>(&self, py: Python<'py>) -> Option<Bound<'py, PyArray1<f64>>> {
        self.com.map(|c| PyArray1::from_slice(py, &c))
    }
    /// Signed distances (m, positive inside) of N points (N × 2) to the boundary; NaN
    /// without a polygon.
    fn _margins<'py>(
        &self,
        py: Python<'py>,
        points: PyReadonlyArray2<'py, f64>,
    ) -> PyResult<Bound<'py, PyArray1<f64>>> {
        let pts = rows_of::<2>(&points, "com")?;
        let d: Vec<f64> = match self.polygon() {
            Some(p) => pts
                .iter()
                .map(|q| p.signed_distance(*q).unwrap_or(f64::NAN))
                .collect(),
            None => vec![f64::NAN; pts.len()],
        };
        Ok(PyArray1::from_vec(py, d))
    }
    /// Whether each of N points (N × 2) is inside or within `tol` (m) of the polygon.
    fn _contains<'py>(
        &self,
        py: Python<'py>,
        points: PyReadonlyArray2<'py, f64>,
        tol: f64,
    ) -> PyResult<Bound<'py, PyArray1<bool>>> {
        if !(tol.is_finite() && (0.0..=1e3).contains(&tol)) {
            return Err(input_error(
                py,
                format!("tol: {tol} m; give a finite tolerance in [0, 1000] m"),
            ));
        }
        let pts = rows_of::<2>(&points, "points")?;
        let b: Vec<bool> = match self.polygon() {
            Some(p) => pts.iter().map(|q| p.contains(*q, tol)).collect(),
            None => vec![false; pts.len()],
        };
        Ok(PyArray1::from_vec(py, b))
    }
    /// `(centre, radius)` of the largest inscribed disc, or `None` without a polygon.
    #[getter]
    fn chebyshev_centre<'py>(&self, py: Python<'py>) -> Option<(Bound<'py, PyArray1<f64>>, f64)> {
        let c = self
            .polygon()
            .filter(|p| !p.is_empty())?
            .chebyshev(self.backend)?;
        Some((PyArray1::from_slice(py, &c.center), c.radius))
    }
    fn __repr__(&self) -> String {
        format!(
            "Region({}, {}, {} vertices, area {:.6} m²)",
            self.kind,
            self.status,
            self.polygon().map_or(0, |p| p.len()),
            self.area()
        )
    }
}

/// One region of one stance.
#[pyfunction]
fn region(py: Python<'_>, stance: &Stance, kind: &str) -> PyResult<Region> {
    let kind = region_kind(py, kind)?;
    stance.check_kind(py, kind)?;
    let s = stance.clone();
    Ok(py.detach(|| WORKSPACE.with(|ws| s.region(kind, &mut ws.borrow_mut()))))
}

thread_local! {
    /// The solver workspace of single `region` calls on this thread, reused (as a batch
    /// worker reuses its own): no allocation per call. Results do not depend on what the
    /// workspace solved before (tested: a batch equals single calls).
    static WORKSPACE: std::cell::RefCell<RegionWorkspace> = std::cell::RefCell::new(RegionWorkspace::new());
}

/// A region from a polygon's vertices (a global or reachable region of an `eval` answer):
/// the queries (margins, containment, Chebyshev disc) on their convex hull.
#[pyfunction]
#[pyo3(signature = (kind, status, vertices, solver=None))]
fn _polygon_region(
    py: Python<'_>,
    kind: String,
    status: String,
    vertices: PyReadonlyArray2<'_, f64>,
    solver: Option<&str>,
) -> PyResult<Region> {
    let backend = legfeas::analysis::backend(solver).map_err(|e| input_error(py, e.to_string()))?;
    let pts = rows_of::<2>(&vertices, "vertices")?;
    if let Some(p) = pts.iter().flatten().find(|x| !x.is_finite()) {
        return Err(input_error(py, format!("vertices: {p} is not finite")));
    }
    let polygon = legfeas::geometry::ConvexPolygon::hull(&pts);
    let outcome = RegionOutcome {
        status: legfeas::feasibility::RegionStatus::Ok,
        area: polygon.area(),
        polygon,
        outer: Default::default(),
        outer_area: 0.0,
        solves: 0,
        rays: Vec::new(),
        method: Default::default(),
    };
    Ok(Region {
        kind,
        status,
        detail: None,
        outcome: Some(outcome),
        com: None,
        backend,
    })
}

/// The regions of N stances, in parallel (one workspace per thread), in order.
#[pyfunction]
#[pyo3(signature = (stances, kind, threads=0))]
fn regions(
    py: Python<'_>,
    stances: Vec<Stance>,
    kind: &str,
    threads: usize,
) -> PyResult<Vec<Region>> {
    let kind = region_kind(py, kind)?;
    for s in &stances {
        s.check_kind(py, kind)?;
    }
    let r = py.detach(|| {
        batch::map(
            "stances",
            &stances,
            threads,
            RegionWorkspace::new,
            |ws, s| s.region(kind, ws),
        )
    });
    r.map_err(|e| batch_error(py, e))
}

/// A batch refused (too many items or threads: bad input) or whose pool did not start.
fn batch_error(py: Python<'_>, e: BatchError) -> PyErr {
    match e {
        BatchError::Pool(m) => run_error(py, m),
        other => input_error(py, other.to_string()),
    }
}

/// A stance from raw limb data (the `eval` §4.1 keys: mass, contacts with positions,
/// normals, friction and actuation Jacobians and torque limits, …).
#[pyfunction]
fn raw_stance(py: Python<'_>, problem: &Bound<'_, PyDict>) -> PyResult<Stance> {
    let Value::Object(mut v) = to_value(problem, 0)? else {
        unreachable!("a dict")
    };
    // Validated for the feasible region when every contact has its actuation, else for the
    // friction region only (as an eval problem of that kind would be).
    let actuated = match v.get("contacts") {
        Some(Value::Array(cs)) => cs.iter().all(|c| c.get("actuation").is_some()),
        _ => true,
    };
    let kind = if actuated { "feasible" } else { "friction" };
    v.insert("kind".into(), Value::String(kind.into()));
    match eval::parse_value_with(Value::Object(v), &cwd_models()) {
        Ok(Problem::Region(p)) => Ok(Stance {
            inner: Arc::new(Inner::Raw {
                stance: p.stance,
                config: p.config,
                com: p.com,
                friction_only: !actuated,
            }),
        }),
        Ok(_) => Err(input_error(
            py,
            "model: a raw stance has no model; use Robot.stance".into(),
        )),
        Err(e) => Err(problem_error(py, e, &[])),
    }
}

/// `legfeas eval` in process: the problem as a dict, the answer as a dict (models by name
/// or by path relative to `base`).
#[pyfunction]
#[pyo3(name = "eval", signature = (problem, base=None))]
fn eval_py<'py>(
    py: Python<'py>,
    problem: &Bound<'py, PyAny>,
    base: Option<PathBuf>,
) -> PyResult<Bound<'py, PyAny>> {
    let v = to_value(problem, 0)?;
    let files = FileModels {
        base: base.unwrap_or_else(|| PathBuf::from(".")),
    };
    let p = py
        .detach(|| eval::parse_value_with(v, &files))
        .map_err(|e| problem_error(py, e, &[]))?;
    solve_to_py(py, &p)
}

// ---------------------------------------------------------------------------------------
// Wrench polytopes

/// The FWP, capped CWC and AWP of a set of contacts; factors of any wrenches against them.
#[pyclass(frozen, module = "legfeas")]
pub struct WrenchPolytopes {
    rated: legfeas::analysis::wrench::Rated,
    backend: Backend,
    answer: Value,
}

#[pymethods]
impl WrenchPolytopes {
    /// The `legfeas eval` answer (statuses, vertex counts, centres, the factors of the
    /// wrenches given).
    #[getter]
    fn answer<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        to_py(py, &self.answer)
    }
    /// Vertices (6-D wrenches: force N, torque N·m about the world origin) of `which` =
    /// "fwp", "cwc" or "awp", m × 6.
    fn _vertices<'py>(&self, py: Python<'py>, which: &str) -> PyResult<Bound<'py, PyArray2<f64>>> {
        let p = self.polytope(py, which)?;
        let flat: Vec<f64> = p.vertices.iter().flatten().copied().collect();
        Ok(Array2::from_shape_vec((p.vertices.len(), 6), flat)
            .expect("m × 6")
            .into_pyarray(py))
    }
    fn _status(&self, py: Python<'_>, which: &str) -> PyResult<&'static str> {
        Ok(self.polytope(py, which)?.status.name())
    }
    /// Feasibility factors of N wrenches (N × 6) against `which`, in parallel; NaN where
    /// there is none (the polytope failed, the wrench is off a flat polytope's span).
    fn _factors<'py>(
        &self,
        py: Python<'py>,
        which: &str,
        wrenches: PyReadonlyArray2<'py, f64>,
    ) -> PyResult<Bound<'py, PyArray1<f64>>> {
        let ws = rows_of::<6>(&wrenches, "wrenches")?;
        if ws.len() > bounds::MAX_WRENCHES {
            return Err(input_error(
                py,
                format!(
                    "wrenches: {} rows; rate at most {} per call (one LP each)",
                    ws.len(),
                    bounds::MAX_WRENCHES
                ),
            ));
        }
        for (i, w) in ws.iter().enumerate() {
            legfeas::analysis::check(&format!("wrenches[{i}]"), w, &bounds::WRENCH)
                .map_err(|e| input_error(py, e.to_string()))?;
        }
        let k = self.which(py, which)?;
        let poly = self.polytope(py, which)?;
        let centre: Option<Wrench> = match k {
            0 | 1 => self.rated.centres[k],
            _ => (poly.status == legfeas::wrench::WrenchStatus::Ok)
                .then(|| legfeas::wrench::vertex_mean(&poly.vertices)),
        };
        let b = self.backend;
        let out = py.detach(|| match centre {
            Some(c) => batch::map(
                "wrenches",
                &ws,
                0,
                || (),
                |_, w| factor_from_vertices(&poly.vertices, &c, w, b).unwrap_or(f64::NAN),
            ),
            None => Ok(vec![f64::NAN; ws.len()]),
        });
        let out = out.map_err(|e| batch_error(py, e))?;
        Ok(PyArray1::from_vec(py, out))
    }
}

impl WrenchPolytopes {
    fn which(&self, py: Python<'_>, which: &str) -> PyResult<usize> {
        match which {
            "fwp" => Ok(0),
            "cwc" => Ok(1),
            "awp" => Ok(2),
            o => Err(input_error(
                py,
                format!(
                    "which: \"{}\"; use \"fwp\", \"cwc\" or \"awp\"",
                    bounds::echo(o)
                ),
            )),
        }
    }
    fn polytope(&self, py: Python<'_>, which: &str) -> PyResult<&legfeas::wrench::WrenchPolytope> {
        Ok(match self.which(py, which)? {
            0 => &self.rated.fwp,
            1 => &self.rated.cwc,
            _ => &self.rated.awp,
        })
    }
}

/// The wrench polytopes of an `eval` `wrench_polytope` problem (a dict), kept for factors.
#[pyfunction]
fn _wrench_polytopes(py: Python<'_>, problem: &Bound<'_, PyDict>) -> PyResult<WrenchPolytopes> {
    let Value::Object(mut v) = to_value(problem, 0)? else {
        unreachable!("a dict")
    };
    v.insert("kind".into(), Value::String("wrench_polytope".into()));
    let p = match eval::parse_value_with(Value::Object(v), &cwd_models()) {
        Ok(Problem::Fwp(p)) => p,
        Ok(_) => unreachable!("a wrench_polytope problem"),
        Err(e) => return Err(problem_error(py, e, &[])),
    };
    let solution =
        py.detach(|| eval::solve(&Problem::Fwp(p.clone()), &mut eval::Workspace::default()));
    let answer = eval::to_json(&solution);
    let eval::Solution::Fwp { rated, .. } = solution else {
        unreachable!("an FWP answer")
    };
    Ok(WrenchPolytopes {
        rated,
        backend: p.settings.backend,
        answer,
    })
}

/// The wrench polytopes of a stance's contacts (a model stance after IK, or raw).
#[pyfunction]
#[pyo3(signature = (stance, solver=None))]
fn _stance_wrench_polytopes(
    py: Python<'_>,
    stance: &Stance,
    solver: Option<&str>,
) -> PyResult<WrenchPolytopes> {
    let backend = legfeas::analysis::backend(solver).map_err(|e| input_error(py, e.to_string()))?;
    let Some(core) = stance.core() else {
        return Err(input_error(
            py,
            format!(
                "stance: {}; no contacts to build polytopes of",
                stance.status()
            ),
        ));
    };
    if !core.shared.is_empty() {
        return Err(input_error(py, "stance: wrench polytopes of limbs with soles are not built (a sole's corners share the limb's torques)".into()));
    }
    let settings = legfeas::analysis::wrench::RateSettings {
        centre: legfeas::wrench::Centre::VertexMean,
        with_face_form: false,
        backend,
    };
    let rated = py
        .detach(|| legfeas::analysis::wrench::rate(&core.contacts, core.friction, &[], &settings));
    Ok(WrenchPolytopes {
        rated,
        backend,
        answer: Value::Null,
    })
}

// ---------------------------------------------------------------------------------------
// Jobs

/// A job file's plan: what `legfeas plan` prints, and its numbers.
#[pyfunction]
fn plan<'py>(py: Python<'py>, job: PathBuf) -> PyResult<Bound<'py, PyDict>> {
    let plan = app::plan_job(&job).map_err(|e| app_error(py, e))?;
    let d = PyDict::new(py);
    d.set_item("name", &plan.name)?;
    d.set_item("output", &plan.output)?;
    d.set_item("tasks", plan.n_tasks)?;
    d.set_item("chunks", plan.n_tasks.div_ceil(plan.chunk_size as u64))?;
    d.set_item("chunk_size", plan.chunk_size)?;
    d.set_item("fingerprint", &plan.fingerprint)?;
    d.set_item("model", &plan.model_name)?;
    d.set_item("notes", &plan.notes)?;
    d.set_item("text", plan.describe())?;
    Ok(d)
}

/// Counts the rows of finished chunks (worker threads) and says stop when asked.
struct Tally {
    tasks: AtomicU64,
    stop: AtomicBool,
}

impl Progress for Tally {
    fn chunk_done(&self, _chunk: u64, counts: &Counts) {
        self.tasks.fetch_add(counts.tasks, Ordering::Relaxed);
    }
    fn cancelled(&self) -> bool {
        self.stop.load(Ordering::Relaxed)
    }
}

/// Runs (or resumes) a job; see `legfeas.run`.
#[pyfunction]
#[pyo3(signature = (job, threads=0, output=None, restart=false, shard_index=None, shard_count=1, progress=None))]
#[allow(clippy::too_many_arguments)]
fn run<'py>(
    py: Python<'py>,
    job: PathBuf,
    threads: usize,
    output: Option<PathBuf>,
    restart: bool,
    shard_index: Option<u64>,
    shard_count: u64,
    progress: Option<Bound<'py, PyAny>>,
) -> PyResult<Bound<'py, PyDict>> {
    // The index as `legfeas run` takes it: given, else the scheduler's variable.
    let shard = app::shard_of(shard_index, shard_count).map_err(|e| app_error(py, e))?;
    // The plan's own parallel work (the CVT and the rounds of adaptive samples) keeps to
    // `threads` too.
    let pool = app::planning_pool(threads).map_err(|e| app_error(py, e))?;
    let pool = pool.as_ref();
    let plan = app::within(pool, || app::plan_job(&job)).map_err(|e| app_error(py, e))?;
    let opts = RunOptions {
        threads,
        shard,
        output,
        restart,
    };
    let tally = Tally {
        tasks: AtomicU64::new(0),
        stop: AtomicBool::new(false),
    };
    // Raised after the run has stopped cleanly: Ctrl-C, or the progress callback's own.
    let raised: Mutex<Option<PyErr>> = Mutex::new(None);
    let result = std::thread::scope(|s| {
        let handle = s.spawn(|| app::within(pool, || app::run_plan(&plan, &opts, &tally)));
        loop {
            let done = py.detach(|| {
                for _ in 0..10 {
                    if handle.is_finished() {
                        return true;
                    }
                    std::thread::sleep(std::time::Duration::from_millis(5));
                }
                handle.is_finished()
            });
            let n = tally.tasks.swap(0, Ordering::Relaxed);
            let mut slot = raised.lock().unwrap();
            if slot.is_none() {
                if let (Some(cb), true) = (&progress, n > 0) {
                    if let Err(e) = cb.call1((n,)) {
                        *slot = Some(e);
                    }
                }
                if let Err(e) = py.check_signals() {
                    *slot = Some(e);
                }
                if slot.is_some() {
                    tally.stop.store(true, Ordering::Relaxed);
                }
            }
            drop(slot);
            if done {
                break;
            }
        }
        handle.join().expect("the run thread does not panic")
    });
    let n = tally.tasks.swap(0, Ordering::Relaxed);
    if let Some(e) = raised.into_inner().unwrap() {
        return Err(e);
    }
    if let (Some(cb), true) = (&progress, n > 0) {
        cb.call1((n,))?;
    }
    let summary = match result {
        Ok(s) => s,
        Err(app::Error::Exec(ExecError::Cancelled)) => {
            return Err(PyKeyboardInterrupt::new_err(
                "the run was interrupted; run again to resume",
            ))
        }
        Err(e) => return Err(app_error(py, e)),
    };
    let d = PyDict::new(py);
    d.set_item("output", summary.output.display().to_string())?;
    d.set_item("chunks", summary.chunks)?;
    d.set_item("skipped_chunks", summary.skipped)?;
    d.set_item("tasks", summary.counts.tasks)?;
    d.set_item("rows", summary.counts.rows)?;
    let by = PyDict::new(py);
    for (k, v) in &summary.counts.by_status {
        by.set_item(k, v)?;
    }
    d.set_item("by_status", by)?;
    d.set_item("too_many_failures", summary.too_many_failures)?;
    d.set_item("hint", app::uniform_failure(&summary.counts))?;
    Ok(d)
}

/// Benchmark hook: the time (µs) of each of `repeats` region computations of `stance` in
/// Rust, one workspace, no Python in between — the reference that `benches/python.py`
/// compares a call from Python with.
#[pyfunction]
fn _time_region(py: Python<'_>, stance: &Stance, kind: &str, repeats: usize) -> PyResult<Vec<f64>> {
    let kind = region_kind(py, kind)?;
    stance.check_kind(py, kind)?;
    if repeats == 0 || repeats > 1_000_000 {
        return Err(input_error(
            py,
            format!("repeats: {repeats}; give 1 to 1000000"),
        ));
    }
    let s = stance.clone();
    // The workspace of single calls, so that both paths see the same solver state.
    Ok(py.detach(|| {
        WORKSPACE.with(|ws| {
            let mut ws = ws.borrow_mut();
            (0..repeats)
                .map(|_| {
                    let t = std::time::Instant::now();
                    std::hint::black_box(s.region(kind, &mut ws));
                    t.elapsed().as_secs_f64() * 1e6
                })
                .collect()
        })
    }))
}

/// The shipped model names.
#[pyfunction]
fn shipped_models() -> Vec<&'static str> {
    legfeas::robot::shipped::names()
}

#[pymodule]
fn _legfeas(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_class::<Robot>()?;
    m.add_class::<Stance>()?;
    m.add_class::<Region>()?;
    m.add_class::<WrenchPolytopes>()?;
    m.add_function(wrap_pyfunction!(region, m)?)?;
    m.add_function(wrap_pyfunction!(regions, m)?)?;
    m.add_function(wrap_pyfunction!(raw_stance, m)?)?;
    m.add_function(wrap_pyfunction!(_polygon_region, m)?)?;
    m.add_function(wrap_pyfunction!(eval_py, m)?)?;
    m.add_function(wrap_pyfunction!(_wrench_polytopes, m)?)?;
    m.add_function(wrap_pyfunction!(_stance_wrench_polytopes, m)?)?;
    m.add_function(wrap_pyfunction!(plan, m)?)?;
    m.add_function(wrap_pyfunction!(run, m)?)?;
    m.add_function(wrap_pyfunction!(shipped_models, m)?)?;
    m.add_function(wrap_pyfunction!(_time_region, m)?)?;
    m.add("ENGINE_VERSION", env!("CARGO_PKG_VERSION"))?;
    Ok(())
}
