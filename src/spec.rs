//! An environment's spec ([`EnvSpec`]) and keywords as Python dicts and lists.

use pyo3::prelude::*;
use pyo3::types::{PyDict, PyList};
use tandemlift_tasks::rl::config::{Domain, Keyword, KeywordValue};
use tandemlift_tasks::rl::observation::Component;
use tandemlift_tasks::rl::spec::{ActionComponent, AgentSpec, EnvSpec};

fn keyword_value<'py>(py: Python<'py>, v: &KeywordValue) -> PyResult<Bound<'py, PyAny>> {
    use KeywordValue as K;
    Ok(match v {
        K::Str(s) => s.into_pyobject(py)?.into_any(),
        K::OptStr(s) => s.into_pyobject(py)?.into_any(),
        K::Int(i) => i.into_pyobject(py)?.into_any(),
        K::Bool(b) => b.into_pyobject(py)?.to_owned().into_any(),
        K::Float(f) => f.into_pyobject(py)?.into_any(),
        K::OptFloat(f) => f.into_pyobject(py)?.into_any(),
        K::Bounds(b) => (b[0], b[1], b[2], b[3]).into_pyobject(py)?.into_any(),
    })
}

/// The Python type name of a keyword's kind, as a signature annotation writes it.
fn kind_name(v: &KeywordValue) -> &'static str {
    use KeywordValue as K;
    match v {
        K::Str(_) => "str",
        K::OptStr(_) => "str | None",
        K::Int(_) => "int",
        K::Bool(_) => "bool",
        K::Float(_) => "float",
        K::OptFloat(_) => "float | None",
        K::Bounds(_) => "tuple[float, float, float, float]",
    }
}

/// `{name, default, type, doc, unit, choices, min, max}` of each keyword (`choices` None but
/// for a set of names; `min` / `max` None but for a range; `min` alone is exclusive).
pub(crate) fn keywords_to_py<'py>(
    py: Python<'py>,
    keywords: &[Keyword],
) -> PyResult<Bound<'py, PyList>> {
    keyword_table(py, keywords, "default")
}

/// The keywords as [`keywords_to_py`], each one's value under `label` (`default` for the
/// table of defaults, `value` for an environment's own).
fn keyword_table<'py>(
    py: Python<'py>,
    keywords: &[Keyword],
    label: &str,
) -> PyResult<Bound<'py, PyList>> {
    let out = PyList::empty(py);
    for k in keywords {
        let d = PyDict::new(py);
        d.set_item("name", k.name)?;
        d.set_item(label, keyword_value(py, &k.value)?)?;
        d.set_item("type", kind_name(&k.value))?;
        d.set_item("doc", k.doc)?;
        let (choices, min, max, unit) = match &k.domain {
            Domain::Any => (None, None, None, k.unit),
            Domain::Choice(names) => (Some(names.to_vec()), None, None, k.unit),
            // A range carries its own unit: the one the limits table declares.
            Domain::Range(r) => (None, Some(r.min), Some(r.max), r.unit),
            Domain::Above(min) => (None, Some(*min), None, k.unit),
        };
        d.set_item("unit", unit)?;
        d.set_item("choices", choices)?;
        d.set_item("min", min)?;
        d.set_item("max", max)?;
        out.append(d)?;
    }
    Ok(out)
}

fn component_to_py<'py>(py: Python<'py>, c: &Component) -> PyResult<Bound<'py, PyDict>> {
    let d = PyDict::new(py);
    d.set_item("name", c.name)?;
    d.set_item("meaning", c.meaning)?;
    d.set_item("unit", c.unit)?;
    d.set_item("scale", c.scale.label())?;
    d.set_item("frame", c.frame)?;
    Ok(d)
}

/// `action` and `observation` of an agent's dict: one dict per component, in vector order.
pub(crate) fn layouts_to_py<'py>(
    d: &Bound<'py, PyDict>,
    action: &[ActionComponent],
    observation: &[Component],
) -> PyResult<()> {
    let py = d.py();
    let list = PyList::empty(py);
    for c in action {
        let e = PyDict::new(py);
        e.set_item("name", &c.name)?;
        e.set_item("unit", c.unit)?;
        e.set_item("message", c.message)?;
        list.append(e)?;
    }
    d.set_item("action", list)?;
    let obs = PyList::empty(py);
    for c in observation {
        obs.append(component_to_py(py, c)?)?;
    }
    d.set_item("observation", obs)
}

fn agent_to_py<'py>(py: Python<'py>, a: &AgentSpec) -> PyResult<Bound<'py, PyDict>> {
    let d = PyDict::new(py);
    d.set_item("name", a.name)?;
    d.set_item("role", a.role.name())?;
    d.set_item("action_mode", a.action_mode.name())?;
    d.set_item("action_level", a.action_level.name())?;
    d.set_item("message_size", a.message_size)?;
    layouts_to_py(&d, &a.action, &a.observation)?;
    d.set_item("info", a.info.clone())?;
    let reward = PyList::empty(py);
    for p in &a.reward {
        let e = PyDict::new(py);
        e.set_item("key", p.key)?;
        e.set_item("coefficient", p.coefficient)?;
        reward.append(e)?;
    }
    d.set_item("reward", reward)?;
    Ok(d)
}

/// The dict `NativeVecEnv.spec()` returns: `keywords` (as [`keywords_to_py`], with the
/// environment's `value` in place of `default`), `agents` (one
/// dict per learned agent in row order: `name`, `role`, `action_mode`, `action_level`,
/// `message_size`, `action` (`name`, `unit`, `message`), `observation` (`name`, `meaning`,
/// `unit`, `scale`, `frame`), `info` (its columns) and `reward` (`key`, `coefficient`: the
/// reward is the sum of coefficient * info[key])), and `info`, every column of a row.
pub(crate) fn spec_to_py<'py>(py: Python<'py>, spec: &EnvSpec) -> PyResult<Bound<'py, PyDict>> {
    let d = PyDict::new(py);
    d.set_item("keywords", keyword_table(py, &spec.keywords, "value")?)?;
    let agents = PyList::empty(py);
    for a in &spec.agents {
        agents.append(agent_to_py(py, a)?)?;
    }
    d.set_item("agents", agents)?;
    d.set_item("info", spec.info.clone())?;
    Ok(d)
}
