//! The Python module `tandemlift._core`: TandemLift's Rust core seen from Python.
//!
//! Every entry point validates its input and converts errors to `TandemLiftError`; every call
//! into Rust that could panic runs under `catch_unwind`, so a panic surfaces as a Python
//! exception instead of crossing the FFI boundary.

use numpy::{IntoPyArray, PyArray1, PyArrayMethods};
use pyo3::create_exception;
use pyo3::exceptions::PyException;
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyList};
use std::panic::{catch_unwind, AssertUnwindSafe};
use tandemlift_baselines::closed_loop::ClosedLoop;
use tandemlift_baselines::gains::GainChoice;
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
    #[pyo3(signature = (scenario, seed = 0, scenario_file = None, gains = "tuned"))]
    fn new(scenario: &str, seed: i64, scenario_file: Option<&str>, gains: &str) -> PyResult<Self> {
        if seed < 0 {
            return Err(TandemLiftError::new_err(format!(
                "seed must be a non-negative integer, got {seed}"
            )));
        }
        let inner = guarded(|| {
            let mut spec = scenarios::by_name_with(scenario, GainChoice::parse(gains)?)?;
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

    /// The obstacle world of a planning scenario (`obstacles`, `popup`), None for the others: a
    /// dict with `occupancy` (2-D uint8 array, rows from the lowest y, 1 = occupied; the true
    /// world, popped-up obstacles that have appeared included: draw with `origin='lower'`),
    /// `resolution` [m/cell], `origin` (x, y) of the lower-left corner, `extent`
    /// (x0, x1, y0, y1), `start` / `goal` (x, y, theta of c2), `goal_tolerance`, `popups` (list of
    /// dicts `time`, `min`, `max`, `detected`), `plans` (list of dicts: `t` when it took effect,
    /// `start`, `path` (N, 3) x y theta of the hybrid A* path, `waypoints` (M, 2), `reference`
    /// (K, 3) t x y of the minimum-snap reference in run time, `expanded`, `planning_ms`), and
    /// `uav_radius` / `bar_radius` of the collision check.
    fn world<'py>(&self, py: Python<'py>) -> PyResult<Option<Bound<'py, PyDict>>> {
        let Some(view) = self.inner.world_view() else {
            return Ok(None);
        };
        let d = PyDict::new(py);
        let m = &view.map;
        let grid = PyArray1::from_vec(py, m.occupied.clone()).reshape([m.height, m.width])?;
        d.set_item("occupancy", grid)?;
        d.set_item("resolution", m.resolution)?;
        d.set_item("origin", (m.origin[0], m.origin[1]))?;
        d.set_item(
            "extent",
            (
                m.origin[0],
                m.origin[0] + m.width as f64 * m.resolution,
                m.origin[1],
                m.origin[1] + m.height as f64 * m.resolution,
            ),
        )?;
        let pose = |p: &tandemlift_baselines::planning::Pose| (p.x, p.y, p.theta);
        d.set_item("start", pose(&view.start))?;
        d.set_item("goal", pose(&view.goal))?;
        d.set_item("goal_tolerance", view.goal_tolerance)?;
        d.set_item("uav_radius", view.uav_radius)?;
        d.set_item("bar_radius", view.bar_radius)?;
        let popups = PyList::empty(py);
        for o in &view.popups {
            let e = PyDict::new(py);
            e.set_item("time", o.time)?;
            e.set_item("min", (o.min[0], o.min[1]))?;
            e.set_item("max", (o.max[0], o.max[1]))?;
            e.set_item("detected", o.detected)?;
            popups.append(e)?;
        }
        d.set_item("popups", popups)?;
        let rows = |v: &[[f64; 3]]| v.iter().flatten().copied().collect::<Vec<f64>>();
        let plans = PyList::empty(py);
        for p in &view.plans {
            let e = PyDict::new(py);
            e.set_item("t", p.t)?;
            e.set_item("start", pose(&p.start))?;
            e.set_item(
                "path",
                PyArray1::from_vec(py, rows(&p.path)).reshape([p.path.len(), 3])?,
            )?;
            let wps: Vec<f64> = p.waypoints.iter().flatten().copied().collect();
            e.set_item(
                "waypoints",
                PyArray1::from_vec(py, wps).reshape([p.waypoints.len(), 2])?,
            )?;
            e.set_item(
                "reference",
                PyArray1::from_vec(py, rows(&p.reference)).reshape([p.reference.len(), 3])?,
            )?;
            e.set_item("expanded", p.expanded)?;
            e.set_item("planning_ms", p.planning_ms)?;
            plans.append(e)?;
        }
        d.set_item("plans", plans)?;
        Ok(Some(d))
    }

    /// The run's metrics (the content of `metrics.json`).
    fn metrics<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        let s = guarded(|| serde_json::to_string(&self.inner.metrics()))?;
        py.import("json")?.call_method1("loads", (s,))
    }
}

/// Names of the baseline's gain sets (`tuned`, the default, then `paper`).
#[pyfunction]
fn gain_set_names() -> Vec<&'static str> {
    GainChoice::NAMES.to_vec()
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
    m.add_function(wrap_pyfunction!(gain_set_names, m)?)?;
    Ok(())
}
