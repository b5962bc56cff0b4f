//! `ScenarioConfig` for Python: an [`AnyScenario`] built from keyword arguments whose names are
//! the Rust field paths with `.` written as `_` (`plant.damping` → `plant_damping`).

use easc_core::plant::{Integrator, WallContact};
use easc_core::sequence::{Adaptation, BudgetSource, Profile, Segment, TankServo};
use easc_core::{AnyScenario, PaperScenario, ScenarioConfig, System};
use pyo3::exceptions::{PyTypeError, PyValueError};
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyList, PyString, PyTuple};

use crate::errors::core_err;

/// Keyword arguments `ScenarioConfig(...)` and `ScenarioConfig.replace(...)` accept.
pub const KEYS: &[&str] = &[
    "name",
    "dof",
    "period",
    "duration",
    "plant_mass",
    "plant_damping",
    "plant_position",
    "plant_velocity",
    "plant_integrator",
    "plant_environment",
    "model_mass",
    "model_damping",
    "model_position",
    "model_velocity",
    "model_integrator",
    "model_environment",
    "controller_kp",
    "controller_ki",
    "controller_kd",
    "controller_force_limit",
    "lc_model_kp",
    "lc_model_ki",
    "lc_model_kd",
    "lc_model_force_limit",
    "controller_mass",
    "start",
    "waypoints",
    "profile",
    "tank_initial",
    "budget",
    "adaptation",
    "goal_tolerance",
];

/// Numeric keys a sweep may vary (a scalar, broadcast to every degree of freedom).
pub const SWEEP_KEYS: &[&str] = &[
    "period",
    "duration",
    "plant_mass",
    "plant_damping",
    "model_mass",
    "model_damping",
    "controller_kp",
    "controller_ki",
    "controller_kd",
    "controller_force_limit",
    "lc_model_kp",
    "lc_model_ki",
    "lc_model_kd",
    "lc_model_force_limit",
    "controller_mass",
    "tank_initial",
    "goal_tolerance",
    "tank_servo_band",
    "tank_servo_floor",
    "tank_servo_min_rate",
    "tank_servo_slew",
    "tank_servo_kinetic_credit",
];

pub use easc_core::dimensions::lift;

/// The 1-DOF base scenario lifted to `dof` degrees of freedom.
pub fn base_of_dim(base: &ScenarioConfig<1>, dof: usize) -> PyResult<AnyScenario> {
    easc_core::with_dimension!(dof, N => Ok(AnyScenario::from(lift::<N>(base))),
        _ => Err(crate::components::dof_err(dof)))
}

/// Parse a paper scenario name.
pub fn paper_scenario(which: &str) -> PyResult<PaperScenario> {
    match which {
        "ideal" => Ok(PaperScenario::Ideal),
        "friction" => Ok(PaperScenario::Friction),
        "adapted" => Ok(PaperScenario::Adapted),
        other => Err(PyValueError::new_err(format!(
            "invalid parameter `which` = {other:?}: expected \"ideal\", \"friction\" or \"adapted\""
        ))),
    }
}

fn finite_f64(key: &str, v: &Bound<'_, PyAny>) -> PyResult<f64> {
    if v.is_instance_of::<PyString>() || v.is_none() {
        return Err(PyTypeError::new_err(format!(
            "`{key}` must be a number, got {}",
            v.get_type().name()?
        )));
    }
    let x: f64 = v.extract().map_err(|_| {
        PyTypeError::new_err(format!(
            "`{key}` must be a number, got {}",
            v.get_type()
                .name()
                .map(|n| n.to_string())
                .unwrap_or_default()
        ))
    })?;
    check_finite(key, x)
}

/// Reject NaN and ±inf, naming the parameter.
pub fn check_finite(key: &str, x: f64) -> PyResult<f64> {
    if x.is_finite() {
        Ok(x)
    } else {
        Err(PyValueError::new_err(format!(
            "invalid parameter `{key}` = {x}: expected a finite number"
        )))
    }
}

/// A scalar (broadcast) or a sequence of exactly `N` numbers.
fn vec_n<const N: usize>(key: &str, v: &Bound<'_, PyAny>, allow_inf: bool) -> PyResult<[f64; N]> {
    let vals: Vec<f64> = if let Ok(x) = v.extract::<f64>() {
        vec![x; N]
    } else if v.is_instance_of::<PyString>() {
        return Err(PyTypeError::new_err(format!(
            "`{key}` must be a number or a sequence of {N} number(s), got str"
        )));
    } else {
        v.extract::<Vec<f64>>().map_err(|_| {
            PyTypeError::new_err(format!(
                "`{key}` must be a number or a sequence of {N} number(s), got {}",
                v.get_type()
                    .name()
                    .map(|n| n.to_string())
                    .unwrap_or_default()
            ))
        })?
    };
    if vals.len() != N {
        return Err(PyValueError::new_err(format!(
            "invalid parameter `{key}`: expected {N} values (one per degree of freedom), got {}",
            vals.len()
        )));
    }
    let mut out = [0.0; N];
    for (i, x) in vals.into_iter().enumerate() {
        if x.is_nan() || (!allow_inf && x.is_infinite()) {
            let k = if N == 1 {
                key.to_string()
            } else {
                format!("{key}[{i}]")
            };
            return Err(PyValueError::new_err(format!(
                "invalid parameter `{k}` = {x}: expected a finite number"
            )));
        }
        out[i] = x;
    }
    Ok(out)
}

/// Length of a sequence-valued keyword (None for scalars), used to infer the dimension.
pub fn seq_len(v: &Bound<'_, PyAny>) -> Option<usize> {
    if v.is_instance_of::<PyString>() || v.extract::<f64>().is_ok() {
        return None;
    }
    v.len().ok()
}

fn string(key: &str, v: &Bound<'_, PyAny>) -> PyResult<String> {
    v.extract::<String>()
        .map_err(|_| PyTypeError::new_err(format!("`{key}` must be a str")))
}

fn integrator(key: &str, v: &Bound<'_, PyAny>) -> PyResult<Integrator> {
    match string(key, v)?.as_str() {
        "exact_zoh" => Ok(Integrator::ExactZoh),
        "semi_implicit_euler" => Ok(Integrator::SemiImplicitEuler),
        o => Err(PyValueError::new_err(format!(
            "invalid parameter `{key}` = {o:?}: expected \"exact_zoh\" or \"semi_implicit_euler\""
        ))),
    }
}

fn integrator_name(i: Integrator) -> &'static str {
    match i {
        Integrator::ExactZoh => "exact_zoh",
        Integrator::SemiImplicitEuler => "semi_implicit_euler",
    }
}

fn environment<const N: usize>(
    key: &str,
    v: &Bound<'_, PyAny>,
) -> PyResult<Option<WallContact<N>>> {
    if v.is_none() {
        return Ok(None);
    }
    let d = v.cast::<PyDict>().map_err(|_| {
        PyTypeError::new_err(format!(
            "`{key}` must be None or a dict with keys position, stiffness, damping"
        ))
    })?;
    let mut pos = None;
    let mut k = None;
    let mut c = None;
    for (name, val) in d.iter() {
        let name: String = name.extract()?;
        let full = format!("{key}.{name}");
        match name.as_str() {
            "position" => pos = Some(vec_n::<N>(&full, &val, false)?),
            "stiffness" => k = Some(vec_n::<N>(&full, &val, false)?),
            "damping" => c = Some(vec_n::<N>(&full, &val, false)?),
            _ => {
                return Err(PyTypeError::new_err(format!(
                    "unknown key `{name}` in `{key}`: expected position, stiffness, damping"
                )))
            }
        }
    }
    let need = |o: Option<[f64; N]>, n: &str| {
        o.ok_or_else(|| PyValueError::new_err(format!("missing key `{n}` in `{key}`")))
    };
    let wall = WallContact::new(
        need(pos, "position")?,
        need(k, "stiffness")?,
        need(c, "damping")?,
    )
    .map_err(core_err)?;
    Ok(Some(wall))
}

fn adaptation(key: &str, v: &Bound<'_, PyAny>) -> PyResult<Adaptation> {
    if v.is_none() {
        return Ok(Adaptation::None);
    }
    if let Ok(s) = v.extract::<String>() {
        return match s.as_str() {
            "none" => Ok(Adaptation::None),
            "tank_servo" => Ok(Adaptation::TankServo(TankServo::default())),
            o => Err(PyValueError::new_err(format!(
                "invalid parameter `{key}` = {o:?}: expected None, \"none\", \"tank_servo\" or a dict of TankServo fields"
            ))),
        };
    }
    let d = v.cast::<PyDict>().map_err(|_| {
        PyTypeError::new_err(format!(
            "`{key}` must be None, \"none\", \"tank_servo\" or a dict of TankServo fields"
        ))
    })?;
    let mut ts = TankServo::default();
    for (name, val) in d.iter() {
        let name: String = name.extract()?;
        let full = format!("{key}.{name}");
        let x = finite_f64(&full, &val)?;
        set_tank_servo(&mut ts, &name).map(|f| *f = x).ok_or_else(|| {
            PyTypeError::new_err(format!(
                "unknown key `{name}` in `{key}`: expected band, floor, min_rate, slew, kinetic_credit"
            ))
        })?;
    }
    Ok(Adaptation::TankServo(ts))
}

fn set_tank_servo<'a>(ts: &'a mut TankServo, name: &str) -> Option<&'a mut f64> {
    Some(match name {
        "band" => &mut ts.band,
        "floor" => &mut ts.floor,
        "min_rate" => &mut ts.min_rate,
        "slew" => &mut ts.slew,
        "kinetic_credit" => &mut ts.kinetic_credit,
        _ => return None,
    })
}

fn waypoints<const N: usize>(key: &str, v: &Bound<'_, PyAny>) -> PyResult<Vec<Segment<N>>> {
    let err = || {
        PyTypeError::new_err(format!(
            "`{key}` must be a sequence of (goal, duration) pairs, goal a number or {N} numbers"
        ))
    };
    if v.is_instance_of::<PyString>() {
        return Err(err());
    }
    let items: Vec<Bound<'_, PyAny>> = v.extract().map_err(|_| err())?;
    let mut out = Vec::with_capacity(items.len());
    for (i, it) in items.iter().enumerate() {
        let pair: (Bound<'_, PyAny>, Bound<'_, PyAny>) = it.extract().map_err(|_| err())?;
        out.push(Segment {
            goal: vec_n::<N>(&format!("{key}[{i}].goal"), &pair.0, false)?,
            duration: finite_f64(&format!("{key}[{i}].duration"), &pair.1)?,
        });
    }
    Ok(out)
}

/// Apply one keyword argument to a config of dimension `N`.
pub fn apply<const N: usize>(
    c: &mut ScenarioConfig<N>,
    key: &str,
    v: &Bound<'_, PyAny>,
) -> PyResult<()> {
    match key {
        "name" => c.name = string(key, v)?,
        "dof" => {} // handled by the caller
        "period" => c.period = finite_f64(key, v)?,
        "duration" => c.duration = finite_f64(key, v)?,
        "plant_mass" => c.plant.mass = vec_n(key, v, false)?,
        "plant_damping" => c.plant.damping = vec_n(key, v, false)?,
        "plant_position" => c.plant.position = vec_n(key, v, false)?,
        "plant_velocity" => c.plant.velocity = vec_n(key, v, false)?,
        "plant_integrator" => c.plant.integrator = integrator(key, v)?,
        "plant_environment" => c.plant_environment = environment(key, v)?,
        "model_mass" => c.model.mass = vec_n(key, v, false)?,
        "model_damping" => c.model.damping = vec_n(key, v, false)?,
        "model_position" => c.model.position = vec_n(key, v, false)?,
        "model_velocity" => c.model.velocity = vec_n(key, v, false)?,
        "model_integrator" => c.model.integrator = integrator(key, v)?,
        "model_environment" => c.model_environment = environment(key, v)?,
        "controller_kp" => c.controller.kp = vec_n(key, v, false)?,
        "controller_ki" => c.controller.ki = vec_n(key, v, false)?,
        "controller_kd" => c.controller.kd = vec_n(key, v, false)?,
        "controller_force_limit" => c.controller.force_limit = vec_n(key, v, true)?,
        "lc_model_kp" => c.lc_model.kp = vec_n(key, v, false)?,
        "lc_model_ki" => c.lc_model.ki = vec_n(key, v, false)?,
        "lc_model_kd" => c.lc_model.kd = vec_n(key, v, false)?,
        "lc_model_force_limit" => c.lc_model.force_limit = vec_n(key, v, true)?,
        "controller_mass" => c.controller_mass = vec_n(key, v, false)?,
        "start" => c.start = vec_n(key, v, false)?,
        "waypoints" => c.waypoints = waypoints(key, v)?,
        "profile" => {
            c.profile = match string(key, v)?.as_str() {
                "linear" => Profile::Linear,
                "minimum_jerk" => Profile::MinimumJerk,
                o => {
                    return Err(PyValueError::new_err(format!(
                    "invalid parameter `profile` = {o:?}: expected \"linear\" or \"minimum_jerk\""
                )))
                }
            }
        }
        "tank_initial" => c.tank_initial = finite_f64(key, v)?,
        "budget" => {
            c.budget = match string(key, v)?.as_str() {
                "lockstep" => BudgetSource::Lockstep,
                "preview" => BudgetSource::Preview,
                o => {
                    return Err(PyValueError::new_err(format!(
                        "invalid parameter `budget` = {o:?}: expected \"lockstep\" or \"preview\""
                    )))
                }
            }
        }
        "adaptation" => c.adaptation = adaptation(key, v)?,
        "goal_tolerance" => c.goal_tolerance = finite_f64(key, v)?,
        other => return Err(unknown_key(other)),
    }
    Ok(())
}

/// The `TypeError` for an unknown keyword argument.
pub fn unknown_key(key: &str) -> PyErr {
    PyTypeError::new_err(format!(
        "unexpected keyword argument `{key}`; valid: {}",
        KEYS.join(", ")
    ))
}

/// Set a numeric sweep parameter (broadcast to every DOF). Returns false for an unknown key.
pub fn set_scalar<const N: usize>(c: &mut ScenarioConfig<N>, key: &str, x: f64) -> bool {
    match key {
        "period" => c.period = x,
        "duration" => c.duration = x,
        "plant_mass" => c.plant.mass = [x; N],
        "plant_damping" => c.plant.damping = [x; N],
        "model_mass" => c.model.mass = [x; N],
        "model_damping" => c.model.damping = [x; N],
        "controller_kp" => c.controller.kp = [x; N],
        "controller_ki" => c.controller.ki = [x; N],
        "controller_kd" => c.controller.kd = [x; N],
        "controller_force_limit" => c.controller.force_limit = [x; N],
        "lc_model_kp" => c.lc_model.kp = [x; N],
        "lc_model_ki" => c.lc_model.ki = [x; N],
        "lc_model_kd" => c.lc_model.kd = [x; N],
        "lc_model_force_limit" => c.lc_model.force_limit = [x; N],
        "controller_mass" => c.controller_mass = [x; N],
        "tank_initial" => c.tank_initial = x,
        "goal_tolerance" => c.goal_tolerance = x,
        k if k.starts_with("tank_servo_") => {
            let mut ts = match c.adaptation {
                Adaptation::TankServo(ts) => ts,
                Adaptation::None => TankServo::default(),
            };
            match set_tank_servo(&mut ts, &k["tank_servo_".len()..]) {
                Some(f) => *f = x,
                None => return false,
            }
            c.adaptation = Adaptation::TankServo(ts);
        }
        _ => return false,
    }
    true
}

fn arr<'py, const N: usize>(py: Python<'py>, a: &[f64; N]) -> PyResult<Bound<'py, PyAny>> {
    if N == 1 {
        Ok(a[0].into_pyobject(py)?.into_any())
    } else {
        Ok(PyList::new(py, a.iter())?.into_any())
    }
}

/// All parameters as a dict with the keyword names (round-trips through `ScenarioConfig(**d)`).
pub fn to_dict<'py, const N: usize>(
    py: Python<'py>,
    c: &ScenarioConfig<N>,
) -> PyResult<Bound<'py, PyDict>> {
    let d = PyDict::new(py);
    d.set_item("name", &c.name)?;
    d.set_item("dof", N)?;
    d.set_item("period", c.period)?;
    d.set_item("duration", c.duration)?;
    for (prefix, p, env) in [
        ("plant", &c.plant, &c.plant_environment),
        ("model", &c.model, &c.model_environment),
    ] {
        d.set_item(format!("{prefix}_mass"), arr(py, &p.mass)?)?;
        d.set_item(format!("{prefix}_damping"), arr(py, &p.damping)?)?;
        d.set_item(format!("{prefix}_position"), arr(py, &p.position)?)?;
        d.set_item(format!("{prefix}_velocity"), arr(py, &p.velocity)?)?;
        d.set_item(
            format!("{prefix}_integrator"),
            integrator_name(p.integrator),
        )?;
        match env {
            None => d.set_item(format!("{prefix}_environment"), py.None())?,
            Some(w) => {
                let e = PyDict::new(py);
                e.set_item("position", arr(py, &w.position)?)?;
                e.set_item("stiffness", arr(py, &w.stiffness)?)?;
                e.set_item("damping", arr(py, &w.damping)?)?;
                d.set_item(format!("{prefix}_environment"), e)?;
            }
        }
    }
    for (prefix, g) in [("controller", &c.controller), ("lc_model", &c.lc_model)] {
        d.set_item(format!("{prefix}_kp"), arr(py, &g.kp)?)?;
        d.set_item(format!("{prefix}_ki"), arr(py, &g.ki)?)?;
        d.set_item(format!("{prefix}_kd"), arr(py, &g.kd)?)?;
        d.set_item(format!("{prefix}_force_limit"), arr(py, &g.force_limit)?)?;
    }
    d.set_item("controller_mass", arr(py, &c.controller_mass)?)?;
    d.set_item("start", arr(py, &c.start)?)?;
    let wps = PyList::empty(py);
    for s in &c.waypoints {
        wps.append(PyTuple::new(
            py,
            [arr(py, &s.goal)?, s.duration.into_pyobject(py)?.into_any()],
        )?)?;
    }
    d.set_item("waypoints", wps)?;
    d.set_item(
        "profile",
        match c.profile {
            Profile::Linear => "linear",
            Profile::MinimumJerk => "minimum_jerk",
        },
    )?;
    d.set_item("tank_initial", c.tank_initial)?;
    d.set_item(
        "budget",
        match c.budget {
            BudgetSource::Lockstep => "lockstep",
            BudgetSource::Preview => "preview",
        },
    )?;
    match c.adaptation {
        Adaptation::None => d.set_item("adaptation", "none")?,
        Adaptation::TankServo(ts) => {
            let a = PyDict::new(py);
            a.set_item("band", ts.band)?;
            a.set_item("floor", ts.floor)?;
            a.set_item("min_rate", ts.min_rate)?;
            a.set_item("slew", ts.slew)?;
            a.set_item("kinetic_credit", ts.kinetic_credit)?;
            d.set_item("adaptation", a)?;
        }
    }
    d.set_item("goal_tolerance", c.goal_tolerance)?;
    Ok(d)
}

/// A complete scenario of the paper's use case, in any supported dimension.
///
/// Build it from keyword arguments (defaults: the paper's ideal scenario), from
/// ``ScenarioConfig.paper(which)``, or from a model file. Validated on construction: a bad
/// value raises ``ValueError`` naming the parameter, an unknown keyword ``TypeError``.
#[pyclass(name = "ScenarioConfig", module = "easc._easc", frozen, from_py_object)]
#[derive(Clone)]
pub struct PyScenarioConfig {
    /// The scenario.
    pub inner: AnyScenario,
}

/// Validate a scenario by building its system once (errors name the parameter).
pub fn validate(any: &AnyScenario) -> PyResult<()> {
    easc_core::with_scenario!(any, c => System::new(c).map(|_| ()).map_err(core_err))
}

impl PyScenarioConfig {
    /// Apply keyword arguments on top of `base` and validate.
    pub fn with_kwargs(base: AnyScenario, kwargs: Option<&Bound<'_, PyDict>>) -> PyResult<Self> {
        let mut any = base;
        if let Some(kw) = kwargs {
            for (k, v) in kw.iter() {
                let key: String = k.extract()?;
                easc_core::with_scenario!(&mut any, c => apply(c, &key, &v))?;
            }
        }
        validate(&any)?;
        Ok(Self { inner: any })
    }
}

#[pymethods]
impl PyScenarioConfig {
    #[new]
    #[pyo3(signature = (**kwargs))]
    fn new(kwargs: Option<&Bound<'_, PyDict>>) -> PyResult<Self> {
        let mut dof: Option<usize> = None;
        if let Some(kw) = kwargs {
            for (k, v) in kw.iter() {
                let key: String = k.extract()?;
                if !KEYS.contains(&key.as_str()) {
                    return Err(unknown_key(&key));
                }
                if key == "dof" {
                    let d: usize = v
                        .extract()
                        .map_err(|_| PyTypeError::new_err("`dof` must be an int"))?;
                    dof = Some(d);
                }
            }
            if dof.is_none() {
                for key in KEYS {
                    if matches!(
                        *key,
                        "waypoints" | "plant_environment" | "model_environment"
                    ) {
                        continue;
                    }
                    if let Some(v) = kw.get_item(key)? {
                        if let Some(n) = seq_len(&v) {
                            dof = Some(dof.map_or(n, |d: usize| d.max(n)));
                        }
                    }
                }
            }
        }
        let mut base = ScenarioConfig::paper(PaperScenario::Ideal);
        base.name = "custom".into();
        let base = base_of_dim(&base, dof.unwrap_or(1))?;
        Self::with_kwargs(base, kwargs)
    }

    /// One of the paper's three scenarios.
    ///
    /// Parameters
    /// ----------
    /// which : {"ideal", "friction", "adapted"}
    ///     Fig. 8 (model = reality), Fig. 9 (real friction 3 Ns/m), Fig. 10 (3 Ns/m with
    ///     energy-aware time scaling).
    ///
    /// Examples
    /// --------
    /// >>> from easc import ScenarioConfig
    /// >>> ScenarioConfig.paper("friction").to_dict()["plant_damping"]
    /// 3.0
    #[staticmethod]
    fn paper(which: &str) -> PyResult<Self> {
        Ok(Self {
            inner: AnyScenario::D1(ScenarioConfig::paper(paper_scenario(which)?)),
        })
    }

    /// A copy with some parameters changed (same keywords as the constructor, except ``dof``).
    #[pyo3(signature = (**kwargs))]
    fn replace(&self, kwargs: Option<&Bound<'_, PyDict>>) -> PyResult<Self> {
        if let Some(kw) = kwargs {
            for (k, v) in kw.iter() {
                let key: String = k.extract()?;
                if !KEYS.contains(&key.as_str()) {
                    return Err(unknown_key(&key));
                }
                if key == "dof" && v.extract::<usize>().ok() != Some(self.inner.dimension()) {
                    return Err(PyValueError::new_err(
                        "`dof` cannot be changed by replace(); build a new ScenarioConfig",
                    ));
                }
            }
        }
        Self::with_kwargs(self.inner.clone(), kwargs)
    }

    /// All parameters as a dict of keyword arguments.
    fn to_dict<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        easc_core::with_scenario!(&self.inner, c => to_dict(py, c))
    }

    /// Degrees of freedom.
    #[getter]
    fn dof(&self) -> usize {
        self.inner.dimension()
    }

    /// Scenario name.
    #[getter]
    fn name(&self) -> String {
        self.inner.name().to_string()
    }

    /// Sample period [s].
    #[getter]
    fn period(&self) -> f64 {
        easc_core::with_scenario!(&self.inner, c => c.period)
    }

    /// Simulated time [s].
    #[getter]
    fn duration(&self) -> f64 {
        easc_core::with_scenario!(&self.inner, c => c.duration)
    }

    /// Number of ticks a run takes (``round(duration/period) + 1``).
    #[getter]
    fn ticks(&self) -> u64 {
        easc_core::with_scenario!(&self.inner, c => (c.duration / c.period).round() as u64 + 1)
    }

    fn __eq__(&self, other: &Self) -> bool {
        self.inner == other.inner
    }

    /// Pickle / copy support: rebuilt as ``ScenarioConfig(**self.to_dict())`` (validated again).
    fn __reduce__<'py>(
        slf: &Bound<'py, Self>,
    ) -> PyResult<(Bound<'py, PyAny>, Bound<'py, PyTuple>)> {
        let py = slf.py();
        let partial = py.import("functools")?.getattr("partial")?;
        let kwargs = slf.borrow().to_dict(py)?;
        let rebuild = partial.call((slf.get_type(),), Some(&kwargs))?;
        Ok((rebuild, PyTuple::empty(py)))
    }

    fn __repr__(&self) -> String {
        format!(
            "ScenarioConfig(name={:?}, dof={}, period={}, duration={})",
            self.inner.name(),
            self.dof(),
            self.period(),
            self.duration()
        )
    }
}
