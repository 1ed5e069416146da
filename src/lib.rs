//! The Python module `tandemlift._core`: TandemLift's Rust core seen from Python.
//!
//! Every entry point validates its input and converts errors to `TandemLiftError`; every call
//! into Rust that could panic runs under `catch_unwind`, so a panic surfaces as a Python
//! exception instead of crossing the FFI boundary.

use numpy::IntoPyArray;
use pyo3::create_exception;
use pyo3::exceptions::PyException;
use pyo3::prelude::*;
use pyo3::types::PyDict;
use std::panic::{catch_unwind, AssertUnwindSafe};
use tandemlift_baselines::closed_loop::ClosedLoop;
use tandemlift_baselines::scenarios;

mod vec_env;

create_exception!(
    _core,
    TandemLiftError,
    PyException,
    "Invalid input or a failure inside TandemLift's Rust core."
);

/// Runs `f`, turning both its error and any panic into a `TandemLiftError`.
pub(crate) fn guarded<T, E: std::fmt::Display>(f: impl FnOnce() -> Result<T, E>) -> PyResult<T> {
    match catch_unwind(AssertUnwindSafe(f)) {
        Ok(Ok(v)) => Ok(v),
        Ok(Err(e)) => Err(TandemLiftError::new_err(e.to_string())),
        Err(panic) => {
            let msg = panic
                .downcast_ref::<String>()
                .cloned()
                .or_else(|| panic.downcast_ref::<&str>().map(|s| s.to_string()))
                .unwrap_or_else(|| "unknown panic".to_string());
            Err(TandemLiftError::new_err(format!(
                "internal error in the Rust core (please report): {msg}"
            )))
        }
    }
}

/// A run of the paper's baseline on a named scenario, advanced in chunks so that Python can
/// show progress. The GIL is released while it simulates.
#[pyclass(module = "tandemlift._core")]
struct BaselineRun {
    inner: ClosedLoop,
}

#[pymethods]
impl BaselineRun {
    #[new]
    #[pyo3(signature = (scenario, seed = 0, scenario_file = None))]
    fn new(scenario: &str, seed: i64, scenario_file: Option<&str>) -> PyResult<Self> {
        if seed < 0 {
            return Err(TandemLiftError::new_err(format!(
                "seed must be a non-negative integer, got {seed}"
            )));
        }
        let inner = guarded(|| {
            let mut spec = scenarios::by_name(scenario)?;
            if let Some(path) = scenario_file {
                spec.load_env_file(std::path::Path::new(path))?;
            }
            ClosedLoop::new(&spec, seed as u64)
        })?;
        Ok(Self { inner })
    }

    /// Simulate `seconds` more of flight (or up to the scenario's end).
    fn advance(&mut self, py: Python<'_>, seconds: f64) -> PyResult<()> {
        if !(seconds.is_finite() && seconds > 0.0) {
            return Err(TandemLiftError::new_err(format!(
                "advance(seconds): seconds must be finite and > 0, got {seconds}"
            )));
        }
        let inner = &mut self.inner;
        py.detach(|| guarded(|| inner.advance(seconds)))
    }

    /// Simulated time [s].
    #[getter]
    fn time(&self) -> f64 {
        self.inner.time()
    }

    /// The scenario's duration [s].
    #[getter]
    fn duration(&self) -> f64 {
        self.inner.duration()
    }

    /// True once the scenario ended or the run failed (crash, divergence).
    #[getter]
    fn done(&self) -> bool {
        self.inner.done()
    }

    /// Every recorded signal, as a dict of 1-D float64 arrays.
    fn trace<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        let d = PyDict::new(py);
        for (name, col) in self.inner.trace().columns() {
            d.set_item(name, col.into_pyarray(py))?;
        }
        Ok(d)
    }

    /// The run's metrics (the content of `metrics.json`).
    fn metrics<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        let s = guarded(|| serde_json::to_string(&self.inner.metrics()))?;
        py.import("json")?.call_method1("loads", (s,))
    }
}

/// Names of the scenarios `tandemlift run` knows.
#[pyfunction]
fn scenario_names() -> Vec<&'static str> {
    scenarios::NAMES.to_vec()
}

#[pymodule]
fn _core(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add("__version__", env!("CARGO_PKG_VERSION"))?;
    m.add("TandemLiftError", m.py().get_type::<TandemLiftError>())?;
    m.add_class::<BaselineRun>()?;
    m.add_class::<vec_env::NativeVecEnv>()?;
    m.add_function(wrap_pyfunction!(scenario_names, m)?)?;
    Ok(())
}
