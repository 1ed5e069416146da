//! `NativeVecEnv`: a batch of `tandemlift_baselines::rl::TandemEnv`s stepped in one call.
//!
//! Each call validates its whole input first (so bad input never leaves the batch half-stepped),
//! releases the GIL, steps the sub-environments in parallel with rayon and writes the results into
//! numpy arrays the caller preallocated. The sub-environments share nothing and each owns its
//! random streams, and rayon's ordered `collect` puts every result back at its index, so the
//! results are the same bits whatever the number of threads or their scheduling.

use crate::{guarded, TandemLiftError};
use nalgebra::Vector2;
use numpy::{
    IntoPyArray, PyReadonlyArray2, PyReadwriteArray1, PyReadwriteArray2, PyUntypedArrayMethods,
};
use pyo3::exceptions::PyValueError;
use pyo3::prelude::*;
use pyo3::types::PyDict;
use rayon::prelude::*;
use std::path::PathBuf;
use tandemlift_baselines::gains::GainChoice;
use tandemlift_baselines::leader_control::ForceBounds;
use tandemlift_baselines::rl::{
    ActionMode, DisturbanceChoice, EnvConfig, Role, StepInfo, TandemEnv, ACTION_DIM,
    FOLLOWER_OBS_DIM, INFO_DIM, INFO_KEYS, LEADER_OBS_DIM, OBS_LIMIT,
};
use tandemlift_baselines::BaselineError;

const MAX_OBS: usize = if LEADER_OBS_DIM > FOLLOWER_OBS_DIM {
    LEADER_OBS_DIM
} else {
    FOLLOWER_OBS_DIM
};

/// A reset sub-env's first observation and info.
type ResetRow = ([f32; MAX_OBS], StepInfo);

/// When a sub-environment whose episode ended is reset.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Autoreset {
    /// Gymnasium 1.x default: the next step ignores its action and resets.
    NextStep,
    /// SB3: the ending step resets at once; its last observation goes to `final_obs`.
    SameStep,
    /// Never: stepping an ended sub-environment is an error.
    Disabled,
}

impl Autoreset {
    fn parse(s: &str) -> PyResult<Self> {
        match s {
            "next_step" => Ok(Self::NextStep),
            "same_step" => Ok(Self::SameStep),
            "disabled" => Ok(Self::Disabled),
            other => Err(TandemLiftError::new_err(format!(
                "autoreset `{other}`: expected `next_step`, `same_step` or `disabled`"
            ))),
        }
    }
}

/// What one sub-environment's step produced.
struct Outcome {
    obs: [f32; MAX_OBS],
    reward: f64,
    terminated: bool,
    truncated: bool,
    info: StepInfo,
    /// The ended episode's last observation (same-step autoreset only).
    final_obs: Option<[f32; MAX_OBS]>,
    reason: Option<String>,
}

fn step_one(
    env: &mut TandemEnv,
    action: Option<[f32; 2]>,
    mode: Autoreset,
    dim: usize,
) -> Result<Outcome, BaselineError> {
    let mut obs = [0f32; MAX_OBS];
    if mode == Autoreset::NextStep && env.needs_reset() {
        let info = env.reset(None, &mut obs[..dim])?;
        return Ok(Outcome {
            obs,
            reward: 0.0,
            terminated: false,
            truncated: false,
            info,
            final_obs: None,
            reason: None,
        });
    }
    let r = env.step(action, &mut obs[..dim])?;
    let mut final_obs = None;
    if mode == Autoreset::SameStep && (r.terminated || r.truncated) {
        final_obs = Some(obs);
        env.reset(None, &mut obs[..dim])?;
    }
    Ok(Outcome {
        obs,
        reward: r.reward,
        terminated: r.terminated,
        truncated: r.truncated,
        info: r.info,
        final_obs,
        reason: r.reason,
    })
}

fn shape_error(name: &str, got: &[usize], want: &[usize]) -> PyErr {
    TandemLiftError::new_err(format!("{name} has shape {got:?}, expected {want:?}"))
}

fn slice_mut<'a, T: numpy::Element, D: numpy::ndarray::Dimension>(
    name: &str,
    a: &'a mut numpy::PyReadwriteArray<'_, T, D>,
) -> PyResult<&'a mut [T]> {
    a.as_slice_mut()
        .map_err(|e| TandemLiftError::new_err(format!("{name} must be C-contiguous: {e}")))
}

/// A batch of TandemLift RL environments stepped natively (see `tandemlift.envs`).
#[pyclass(module = "tandemlift._core")]
pub struct NativeVecEnv {
    envs: Vec<TandemEnv>,
    autoreset: Autoreset,
    obs_dim: usize,
    step_seconds: f64,
}

impl NativeVecEnv {
    fn env(&self, index: usize) -> PyResult<&TandemEnv> {
        self.envs.get(index).ok_or_else(|| {
            TandemLiftError::new_err(format!(
                "sub-env index {index} out of range for {} envs",
                self.envs.len()
            ))
        })
    }

    fn check_rows(&self, name: &str, shape: &[usize], cols: usize) -> PyResult<()> {
        let want = [self.envs.len(), cols];
        if shape != want {
            return Err(shape_error(name, shape, &want));
        }
        Ok(())
    }

    fn check_len(&self, name: &str, shape: &[usize]) -> PyResult<()> {
        if shape != [self.envs.len()] {
            return Err(shape_error(name, shape, &[self.envs.len()]));
        }
        Ok(())
    }
}

#[pymethods]
impl NativeVecEnv {
    #[new]
    #[pyo3(signature = (
        num_envs, role, scenario = "figure8", disturbance = None, scenario_file = None,
        action_mode = "replace", action_repeat = 5, privileged = false, team_reward = false,
        max_episode_seconds = None, record_trace = false, autoreset = "next_step", entropy = 0,
        leader_bounds = None, follower_bound = 2.0, residual_bound = 1.0, gains = "tuned"
    ))]
    #[allow(clippy::too_many_arguments)]
    fn new(
        num_envs: usize,
        role: &str,
        scenario: &str,
        disturbance: Option<&str>,
        scenario_file: Option<&str>,
        action_mode: &str,
        action_repeat: usize,
        privileged: bool,
        team_reward: bool,
        max_episode_seconds: Option<f64>,
        record_trace: bool,
        autoreset: &str,
        entropy: u64,
        leader_bounds: Option<(f64, f64, f64, f64)>,
        follower_bound: f64,
        residual_bound: f64,
        gains: &str,
    ) -> PyResult<Self> {
        if num_envs == 0 {
            return Err(TandemLiftError::new_err("num_envs must be at least 1"));
        }
        let autoreset = Autoreset::parse(autoreset)?;
        let envs = guarded(|| -> Result<Vec<TandemEnv>, BaselineError> {
            let mut config = EnvConfig::new(Role::parse(role)?);
            config.scenario = scenario.to_string();
            config.disturbance = DisturbanceChoice::parse(disturbance)?;
            config.scenario_file = scenario_file.map(PathBuf::from);
            config.action_mode = ActionMode::parse(action_mode)?;
            config.action_repeat = action_repeat;
            config.privileged = privileged;
            config.team_reward = team_reward;
            config.max_episode_seconds = max_episode_seconds;
            config.record_trace = record_trace;
            if let Some((x_min, x_max, y_min, y_max)) = leader_bounds {
                config.leader_bounds = ForceBounds {
                    x_min,
                    x_max,
                    y_min,
                    y_max,
                };
            }
            config.follower_bound = follower_bound;
            config.residual_bound = residual_bound;
            config.gains = GainChoice::parse(gains)?;
            (0..num_envs)
                .map(|i| TandemEnv::new(config.clone(), entropy.wrapping_add(i as u64)))
                .collect()
        })?;
        let obs_dim = envs[0].obs_dim();
        let step_seconds = guarded(|| envs[0].step_seconds())?;
        Ok(Self {
            envs,
            autoreset,
            obs_dim,
            step_seconds,
        })
    }

    #[getter]
    fn num_envs(&self) -> usize {
        self.envs.len()
    }

    #[getter]
    fn obs_dim(&self) -> usize {
        self.obs_dim
    }

    #[getter]
    fn action_dim(&self) -> usize {
        ACTION_DIM
    }

    #[getter]
    fn obs_limit(&self) -> f32 {
        OBS_LIMIT
    }

    /// Simulated seconds per step.
    #[getter]
    fn step_seconds(&self) -> f64 {
        self.step_seconds
    }

    /// Names of the columns of the `info` array.
    #[staticmethod]
    fn info_keys() -> Vec<&'static str> {
        INFO_KEYS.to_vec()
    }

    /// Resets the sub-envs whose `seeds` entry is given or whose `mask` entry is true (all when
    /// `mask` is None): `Some(seed)` seeds it, `None` draws its next episode seed. Writes their
    /// rows of `obs` (N, obs_dim) and `info` (N, len(info_keys)).
    #[pyo3(signature = (seeds, obs, info, mask = None))]
    fn reset(
        &mut self,
        py: Python<'_>,
        seeds: Vec<Option<u64>>,
        mut obs: PyReadwriteArray2<'_, f32>,
        mut info: PyReadwriteArray2<'_, f64>,
        mask: Option<Vec<bool>>,
    ) -> PyResult<()> {
        let n = self.envs.len();
        if seeds.len() != n {
            return Err(TandemLiftError::new_err(format!(
                "{} seeds for {n} envs",
                seeds.len()
            )));
        }
        let mask = mask.unwrap_or_else(|| vec![true; n]);
        if mask.len() != n {
            return Err(TandemLiftError::new_err(format!(
                "reset mask of length {} for {n} envs",
                mask.len()
            )));
        }
        self.check_rows("obs", obs.shape(), self.obs_dim)?;
        self.check_rows("info", info.shape(), INFO_DIM)?;
        let obs_s = slice_mut("obs", &mut obs)?;
        let info_s = slice_mut("info", &mut info)?;
        let dim = self.obs_dim;
        let envs = &mut self.envs;
        py.detach(|| {
            guarded(|| -> Result<(), BaselineError> {
                let results: Vec<Result<Option<ResetRow>, BaselineError>> = envs
                    .par_iter_mut()
                    .zip(seeds.par_iter().zip(mask.par_iter()))
                    .map(|(env, (seed, m))| {
                        if !*m {
                            return Ok(None);
                        }
                        let mut o = [0f32; MAX_OBS];
                        let i = env.reset(*seed, &mut o[..dim])?;
                        Ok(Some((o, i)))
                    })
                    .collect();
                for (k, r) in results.into_iter().enumerate() {
                    if let Some((o, i)) = r? {
                        obs_s[k * dim..(k + 1) * dim].copy_from_slice(&o[..dim]);
                        info_s[k * INFO_DIM..(k + 1) * INFO_DIM].copy_from_slice(&i.values);
                    }
                }
                Ok(())
            })
        })
    }

    /// Steps every sub-env once. `actions` (N, 2) float32 in [-1, 1] (clipped); with
    /// `baseline = True` they are ignored and each learned UAV flies its baseline controller.
    /// Writes `obs`, `rewards`, `terminated`, `truncated`, `info` and, in same-step mode,
    /// `final_obs` (rows of ended episodes) and `autoreset` (which rows were reset). Returns
    /// `(index, reason)` for every episode that ended in this step.
    #[pyo3(signature = (
        actions, baseline, obs, rewards, terminated, truncated, info,
        final_obs = None, autoreset = None
    ))]
    #[allow(clippy::too_many_arguments)]
    fn step(
        &mut self,
        py: Python<'_>,
        actions: PyReadonlyArray2<'_, f32>,
        baseline: bool,
        mut obs: PyReadwriteArray2<'_, f32>,
        mut rewards: PyReadwriteArray1<'_, f64>,
        mut terminated: PyReadwriteArray1<'_, bool>,
        mut truncated: PyReadwriteArray1<'_, bool>,
        mut info: PyReadwriteArray2<'_, f64>,
        final_obs: Option<PyReadwriteArray2<'_, f32>>,
        autoreset: Option<PyReadwriteArray1<'_, bool>>,
    ) -> PyResult<Vec<(usize, String)>> {
        let n = self.envs.len();
        let dim = self.obs_dim;
        self.check_rows("actions", actions.shape(), ACTION_DIM)?;
        self.check_rows("obs", obs.shape(), dim)?;
        self.check_len("rewards", rewards.shape())?;
        self.check_len("terminated", terminated.shape())?;
        self.check_len("truncated", truncated.shape())?;
        self.check_rows("info", info.shape(), INFO_DIM)?;
        let mode = self.autoreset;
        let (mut final_obs, mut reset_flags) = match (mode, final_obs, autoreset) {
            (Autoreset::SameStep, Some(f), Some(a)) => (Some(f), Some(a)),
            (Autoreset::SameStep, _, _) => {
                return Err(TandemLiftError::new_err(
                    "same-step autoreset needs the final_obs and autoreset buffers",
                ))
            }
            _ => (None, None),
        };
        if let Some(f) = &final_obs {
            self.check_rows("final_obs", f.shape(), dim)?;
        }
        if let Some(a) = &reset_flags {
            self.check_len("autoreset", a.shape())?;
        }
        let view = actions.as_array();
        let mut acts: Vec<Option<[f32; 2]>> = Vec::with_capacity(n);
        for (i, row) in view.rows().into_iter().enumerate() {
            let a = [row[0], row[1]];
            // The only finiteness check of an action (the Python wrapper checks dtype and shape
            // only), so it raises the ValueError the env documents.
            if let Some(j) = a.iter().position(|v| !v.is_finite()) {
                return Err(PyValueError::new_err(format!(
                    "action ({i}, {j}) is {}: actions must be finite",
                    fmt_py_float(a[j])
                )));
            }
            acts.push(if baseline { None } else { Some(a) });
        }
        if mode == Autoreset::Disabled {
            if let Some(i) = self.envs.iter().position(|e| e.needs_reset()) {
                return Err(TandemLiftError::new_err(format!(
                    "sub-env {i}: no running episode (call reset() first)"
                )));
            }
        }
        let obs_s = slice_mut("obs", &mut obs)?;
        let rew_s = slice_mut("rewards", &mut rewards)?;
        let term_s = slice_mut("terminated", &mut terminated)?;
        let trunc_s = slice_mut("truncated", &mut truncated)?;
        let info_s = slice_mut("info", &mut info)?;
        let mut final_s = match final_obs.as_mut() {
            Some(f) => Some(slice_mut("final_obs", f)?),
            None => None,
        };
        let mut flags_s = match reset_flags.as_mut() {
            Some(a) => Some(slice_mut("autoreset", a)?),
            None => None,
        };
        let envs = &mut self.envs;
        py.detach(|| {
            guarded(|| -> Result<Vec<(usize, String)>, BaselineError> {
                let outcomes: Vec<Result<Outcome, BaselineError>> = envs
                    .par_iter_mut()
                    .zip(acts.par_iter())
                    .map(|(env, a)| step_one(env, *a, mode, dim))
                    .collect();
                let mut ended = Vec::new();
                for (k, r) in outcomes.into_iter().enumerate() {
                    let o = r?;
                    obs_s[k * dim..(k + 1) * dim].copy_from_slice(&o.obs[..dim]);
                    rew_s[k] = o.reward;
                    term_s[k] = o.terminated;
                    trunc_s[k] = o.truncated;
                    info_s[k * INFO_DIM..(k + 1) * INFO_DIM].copy_from_slice(&o.info.values);
                    if let Some(f) = final_s.as_deref_mut() {
                        if let Some(fo) = &o.final_obs {
                            f[k * dim..(k + 1) * dim].copy_from_slice(&fo[..dim]);
                        }
                    }
                    if let Some(flags) = flags_s.as_deref_mut() {
                        flags[k] = o.final_obs.is_some();
                    }
                    if let Some(reason) = o.reason {
                        ended.push((k, reason));
                    }
                }
                Ok(ended)
            })
        })
    }

    /// The baseline action of every sub-env (N, 2) as `info` reports it.
    fn baseline_actions<'py>(&self, py: Python<'py>) -> Bound<'py, numpy::PyArray2<f64>> {
        let flat: Vec<f64> = self.envs.iter().flat_map(|e| e.baseline_action()).collect();
        numpy::ndarray::Array2::from_shape_vec((self.envs.len(), 2), flat)
            .unwrap_or_else(|_| numpy::ndarray::Array2::zeros((self.envs.len(), 2)))
            .into_pyarray(py)
    }

    /// From time `at` (default now) sub-env `index`'s leader follows a new minimum-snap reference
    /// from its current reference position through `waypoints`; the follower is not told.
    #[pyo3(signature = (index, waypoints, segment_times, at = None))]
    fn schedule_leader_reference(
        &mut self,
        index: usize,
        waypoints: Vec<(f64, f64)>,
        segment_times: Vec<f64>,
        at: Option<f64>,
    ) -> PyResult<()> {
        self.env(index)?;
        let points: Vec<Vector2<f64>> =
            waypoints.iter().map(|&(x, y)| Vector2::new(x, y)).collect();
        let env = &mut self.envs[index];
        guarded(|| env.schedule_leader_reference(at, &points, &segment_times))
    }

    /// Positions for drawing sub-env `index`: bodies, cable ends, the reference now.
    fn render_state<'py>(&self, py: Python<'py>, index: usize) -> PyResult<Bound<'py, PyDict>> {
        let lp = self
            .env(index)?
            .closed_loop()
            .ok_or_else(|| TandemLiftError::new_err("no episode: call reset() first"))?;
        let t = lp.truth();
        let d = PyDict::new(py);
        let v3 = |v: &nalgebra::Vector3<f64>| (v.x, v.y, v.z);
        d.set_item("time", t.time)?;
        d.set_item("leader", v3(&t.leader.position))?;
        d.set_item("follower", v3(&t.follower.position))?;
        d.set_item("c1", v3(&t.c1_position))?;
        d.set_item("c2", v3(&t.c2_position))?;
        d.set_item("leader_slack", t.leader_cable.slack)?;
        d.set_item("follower_slack", t.follower_cable.slack)?;
        let r = lp.reference_at(t.time);
        d.set_item("reference", (r.p.x, r.p.y))?;
        d.set_item("reference_theta", r.theta)?;
        Ok(d)
    }

    /// `samples` points of sub-env `index`'s reference over the whole episode, (samples, 2).
    fn reference_path<'py>(
        &self,
        py: Python<'py>,
        index: usize,
        samples: usize,
    ) -> PyResult<Bound<'py, numpy::PyArray2<f64>>> {
        let lp = self
            .env(index)?
            .closed_loop()
            .ok_or_else(|| TandemLiftError::new_err("no episode: call reset() first"))?;
        let n = samples.max(2);
        let end = lp.duration();
        let mut flat = Vec::with_capacity(2 * n);
        for k in 0..n {
            let p = lp.reference_at(end * k as f64 / (n - 1) as f64).p;
            flat.extend([p.x, p.y]);
        }
        numpy::ndarray::Array2::from_shape_vec((n, 2), flat)
            .map(|a| a.into_pyarray(py))
            .map_err(|e| TandemLiftError::new_err(e.to_string()))
    }

    /// Seed, scenario and drawn parameters of sub-env `index`'s episode.
    fn episode_info<'py>(&self, py: Python<'py>, index: usize) -> PyResult<Bound<'py, PyDict>> {
        let env = self.env(index)?;
        let lp = env
            .closed_loop()
            .ok_or_else(|| TandemLiftError::new_err("no episode: call reset() first"))?;
        let p = &lp.sim().plant().config().payload;
        let d = PyDict::new(py);
        d.set_item("seed", env.seed())?;
        d.set_item("scenario", &env.config().scenario)?;
        d.set_item("duration", lp.duration())?;
        d.set_item("payload_mass", p.mass)?;
        d.set_item("cable_leader", p.cable_leader)?;
        d.set_item("cable_follower", p.cable_follower)?;
        d.set_item("bar_length", p.length)?;
        Ok(d)
    }

    /// Metrics of sub-env `index`'s episode so far (needs `record_trace=True`).
    fn metrics<'py>(&self, py: Python<'py>, index: usize) -> PyResult<Bound<'py, PyAny>> {
        let lp = self
            .env(index)?
            .closed_loop()
            .ok_or_else(|| TandemLiftError::new_err("no episode: call reset() first"))?;
        let s = guarded(|| serde_json::to_string(&lp.metrics()))?;
        py.import("json")?.call_method1("loads", (s,))
    }

    /// Trace of sub-env `index`'s episode so far (needs `record_trace=True`).
    fn trace<'py>(&self, py: Python<'py>, index: usize) -> PyResult<Bound<'py, PyDict>> {
        let lp = self
            .env(index)?
            .closed_loop()
            .ok_or_else(|| TandemLiftError::new_err("no episode: call reset() first"))?;
        let d = PyDict::new(py);
        for (name, col) in lp.trace().columns() {
            d.set_item(name, col.into_pyarray(py))?;
        }
        Ok(d)
    }
}

/// A non-finite float as Python prints it, for error messages.
fn fmt_py_float(v: f32) -> &'static str {
    if v.is_nan() {
        "nan"
    } else if v > 0.0 {
        "inf"
    } else {
        "-inf"
    }
}
