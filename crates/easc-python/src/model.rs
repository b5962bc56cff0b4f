//! Model files (`easc-model`): load a YAML model into a `Model` holding its `ScenarioConfig`.

use pyo3::exceptions::PyValueError;
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyList};
use std::path::PathBuf;

use crate::errors::guard;
use crate::scenario::PyScenarioConfig;

pyo3::create_exception!(
    _easc,
    ModelError,
    PyValueError,
    "A model file does not conform to the metamodel (or cannot be read).\n\n`diagnostics` lists every problem as a dict with code, kind, line, column, message, help."
);

fn model_error(py: Python<'_>, d: &easc_model::Diagnostics) -> PyErr {
    let list = PyList::empty(py);
    for item in d.errors() {
        let e = PyDict::new(py);
        let _ = e.set_item("code", item.code.as_str());
        let _ = e.set_item("kind", item.code.kind());
        let _ = e.set_item("file", d.file());
        let _ = e.set_item("line", item.span.line);
        let _ = e.set_item("column", item.span.col);
        let _ = e.set_item("message", &item.message);
        let _ = e.set_item("help", item.help.as_deref());
        let _ = list.append(e);
    }
    let err = ModelError::new_err(d.to_string().trim_end().to_string());
    let _ = err.value(py).setattr("diagnostics", list);
    err
}

/// A loaded model: the scenario it lowers to, plus its rates (see :func:`load_model`).
#[pyclass(name = "Model", module = "easc._easc", frozen)]
pub struct PyModel {
    scenario: Py<PyScenarioConfig>,
    loop_period: f64,
    sequence_period: f64,
    divider: u32,
    dir: Option<PathBuf>,
}

#[pymethods]
impl PyModel {
    /// The scenario the model lowers to (run it with :func:`easc.simulate`).
    #[getter]
    fn scenario(&self, py: Python<'_>) -> Py<PyScenarioConfig> {
        self.scenario.clone_ref(py)
    }
    /// Loop-controller period [s].
    #[getter]
    fn loop_period(&self) -> f64 {
        self.loop_period
    }
    /// Sequence-controller period [s] (an integer multiple of ``loop_period``).
    #[getter]
    fn sequence_period(&self) -> f64 {
        self.sequence_period
    }
    /// Loop ticks per sequence tick (``sequence_period / loop_period``): pass it as the
    /// ``divider`` of ``simulate``, ``System`` or ``Controller`` to run at the model's rates.
    #[getter]
    fn divider(&self) -> u32 {
        self.divider
    }
    /// Folder of the model file, if loaded from a path.
    #[getter]
    fn dir(&self) -> Option<String> {
        self.dir.as_ref().map(|d| d.to_string_lossy().into_owned())
    }
    fn __repr__(&self, py: Python<'_>) -> String {
        format!(
            "Model(scenario={:?}, loop_period={}, sequence_period={})",
            self.scenario.borrow(py).inner.name(),
            self.loop_period,
            self.sequence_period
        )
    }
}

fn wrap(
    py: Python<'_>,
    r: Result<easc_model::Model, easc_model::Diagnostics>,
) -> PyResult<PyModel> {
    let m = r.map_err(|d| model_error(py, &d))?;
    Ok(PyModel {
        scenario: Py::new(py, PyScenarioConfig { inner: m.scenario })?,
        loop_period: m.rates.loop_period,
        sequence_period: m.rates.sequence_period,
        divider: m.rates.ratio(),
        dir: m.dir,
    })
}

/// Load a model file (YAML, the easc model language): parse, check, lower to a scenario.
///
/// Parameters
/// ----------
/// path : str or os.PathLike
///
/// Returns
/// -------
/// Model
///
/// Raises
/// ------
/// OSError
///     The file cannot be opened: ``FileNotFoundError``, ``PermissionError``,
///     ``IsADirectoryError``, naming the path.
/// ModelError
///     (a ``ValueError``) with every problem found, each naming file, line and key.
#[pyfunction]
pub fn load_model(py: Python<'_>, path: PathBuf) -> PyResult<PyModel> {
    crate::errors::check_readable(&path)?;
    let r = py.detach(|| guard("load_model", || Ok(easc_model::load_path(&path))))?;
    wrap(py, r)
}

/// Load a model from text (see :func:`load_model`); ``file_name`` is used in messages.
///
/// Examples
/// --------
/// >>> import easc
/// >>> try:
/// ...     easc.load_model_str("easc: 1\nname: broken\n", "broken.yaml")
/// ... except easc.ModelError as e:
/// ...     d = e.diagnostics[0]
/// ...     print(isinstance(e, ValueError), d["file"], d["line"] >= 1, bool(d["message"]))
/// True broken.yaml True True
#[pyfunction]
#[pyo3(signature = (source, file_name = "<string>"))]
pub fn load_model_str(py: Python<'_>, source: &str, file_name: &str) -> PyResult<PyModel> {
    let r = guard("load_model_str", || {
        Ok(easc_model::load_str(source, file_name))
    })?;
    wrap(py, r)
}

/// Register this module's items.
pub fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add("ModelError", m.py().get_type::<ModelError>())?;
    m.add_class::<PyModel>()?;
    m.add_function(wrap_pyfunction!(load_model, m)?)?;
    m.add_function(wrap_pyfunction!(load_model_str, m)?)?;
    Ok(())
}
