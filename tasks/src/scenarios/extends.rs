//! A task file that extends others: `extends = "figure8"` (a named scenario), `extends =
//! "base.toml"` (a file, relative to this file's folder) or a list of them, applied in order,
//! then this file's own tables over them. "Figure-8 with another payload" is three lines:
//!
//! ```toml
//! extends = "figure8"
//! [plant.payload]
//! mass = 0.3
//! ```
//!
//! Tables merge key by key, a later file's value replacing an earlier one's, with three rules
//! where a key-by-key merge would make something no file wrote:
//! - `[task.reference]`, `[task.world]` and `[task.switch]` are replaced whole (a circle's keys
//!   mean nothing to waypoints), and a file that gives a reference drops an earlier world and
//!   the other way round;
//! - `[plant.payload]` over a `payload_preset` starts from that preset's values (so `mass = 0.3`
//!   over `experiment` keeps the experiment's bar), and a `payload_preset` drops an earlier table;
//! - arrays, arrays of tables included (`[[disturbance.impulses]]`), are replaced whole.
//!
//! Every file is checked on its own first (TOML syntax, unknown keys, types: its own lines);
//! a bad value of the merged task names the key and the line of the file that set it.

use crate::error::TaskError;
use std::collections::BTreeMap;
use std::path::PathBuf;
use tandemlift_env::EnvError;
use toml::{Table, Value};

/// Most files in one chain of `extends` (a cycle is refused before this is reached).
pub const MAX_DEPTH: usize = 8;

/// Tables a later file replaces whole.
const WHOLE: &[&str] = &["task.reference", "task.world", "task.switch"];

/// Where a file's relative paths resolve.
#[derive(Debug, Clone, PartialEq)]
pub enum Home {
    /// A folder on disk.
    Disk(PathBuf),
    /// The compiled-in scenarios.
    Embedded,
}

/// One file of a chain.
#[derive(Debug, Clone)]
pub struct Layer {
    /// How errors name it (`tasks/scenarios/figure8.toml`, a path as given).
    pub origin: String,
    pub text: String,
    pub home: Home,
    /// Its identity for cycle detection (a canonical path, or the scenario's name).
    pub id: String,
}

/// The `extends` entries of a document's top level (none, one string, or a list of strings).
pub fn extends_of(layer: &Layer, table: &Table) -> Result<Vec<String>, TaskError> {
    let bad = || {
        TaskError::invalid(
            "extends",
            format!(
                "must be a scenario name or a .toml path, or a list of them (line {} of {})",
                line_of_key(&layer.text, "extends").unwrap_or(1),
                layer.origin
            ),
        )
    };
    match table.get("extends") {
        None => Ok(Vec::new()),
        Some(Value::String(s)) => Ok(vec![s.clone()]),
        Some(Value::Array(items)) => items
            .iter()
            .map(|v| v.as_str().map(str::to_string).ok_or_else(bad))
            .collect(),
        Some(_) => Err(bad()),
    }
}

/// The file, base first, that `first` extends, recursively; `open(name, from)` reads the file
/// `name` names as seen from `from`.
pub fn chain(
    first: Layer,
    open: &dyn Fn(&str, &Layer) -> Result<Layer, TaskError>,
) -> Result<Vec<(Layer, Table)>, TaskError> {
    let mut out = Vec::new();
    let mut path = Vec::new();
    visit(first, open, &mut path, &mut out)?;
    Ok(out)
}

fn visit(
    layer: Layer,
    open: &dyn Fn(&str, &Layer) -> Result<Layer, TaskError>,
    path: &mut Vec<String>,
    out: &mut Vec<(Layer, Table)>,
) -> Result<(), TaskError> {
    if path.contains(&layer.id) {
        return Err(TaskError::invalid(
            "extends",
            format!(
                "{} extends itself (through {})",
                layer.origin,
                path.join(" -> ")
            ),
        ));
    }
    if path.len() >= MAX_DEPTH {
        return Err(TaskError::invalid(
            "extends",
            format!(
                "{} is more than {MAX_DEPTH} files deep ({})",
                layer.origin,
                path.join(" -> ")
            ),
        ));
    }
    let table: Table = layer.text.parse().map_err(|e: toml::de::Error| {
        TaskError::invalid("task", format!("{}: {e}", layer.origin))
    })?;
    let bases = extends_of(&layer, &table)?;
    path.push(layer.id.clone());
    for base in &bases {
        let next = open(base, &layer)?;
        visit(next, open, path, out)?;
    }
    path.pop();
    out.push((layer, table));
    Ok(())
}

/// `text` with its top-level `extends` entry blanked out (same length, same lines), for the
/// checks that read a file on its own.
pub fn without_extends(text: &str) -> String {
    let Ok(doc) = toml::de::DeTable::parse(text) else {
        return text.to_string();
    };
    let mut bytes = text.as_bytes().to_vec();
    for (k, v) in doc.get_ref().iter() {
        if k.get_ref().as_ref() == "extends" {
            let span = k.span().start..v.span().end;
            for b in &mut bytes[span] {
                if *b != b'\n' {
                    *b = b' ';
                }
            }
        }
    }
    String::from_utf8(bytes).unwrap_or_else(|_| text.to_string())
}

/// The merged document of a chain, and which file (index into the chain) set each key path.
pub fn merge(layers: &[(Layer, Table)]) -> Result<(Table, BTreeMap<String, usize>), TaskError> {
    let mut merged = Table::new();
    let mut from = BTreeMap::new();
    for (i, (_, table)) in layers.iter().enumerate() {
        let mut own = table.clone();
        own.remove("extends");
        resolve_payload_preset(&mut merged, &own)?;
        if let Some(Value::Table(task)) = own.get("task") {
            if let Some(Value::Table(m)) = merged.get_mut("task") {
                for (given, drops) in [("reference", "world"), ("world", "reference")] {
                    if task.contains_key(given) {
                        m.remove(drops);
                    }
                }
            }
        }
        merge_into(&mut merged, &own, "", i, &mut from);
    }
    Ok((merged, from))
}

/// `[plant.payload]` over an earlier `payload_preset` starts from the preset; a
/// `payload_preset` drops an earlier `[plant.payload]`.
fn resolve_payload_preset(merged: &mut Table, own: &Table) -> Result<(), TaskError> {
    let Some(Value::Table(plant)) = own.get("plant") else {
        return Ok(());
    };
    let Some(Value::Table(m)) = merged.get_mut("plant") else {
        return Ok(());
    };
    if plant.contains_key("payload_preset") {
        m.remove("payload");
    } else if plant.contains_key("payload") {
        if let Some(Value::String(name)) = m.remove("payload_preset") {
            let preset = tandemlift_env::PayloadParams::preset(&name)?;
            let table = Value::try_from(preset)
                .map_err(|e| EnvError::WorldFile(format!("payload preset `{name}`: {e}")))?;
            m.insert("payload".into(), table);
        }
    }
    Ok(())
}

fn merge_into(
    base: &mut Table,
    over: &Table,
    prefix: &str,
    index: usize,
    from: &mut BTreeMap<String, usize>,
) {
    for (k, v) in over {
        let path = if prefix.is_empty() {
            k.clone()
        } else {
            format!("{prefix}.{k}")
        };
        match (base.get_mut(k), v) {
            (Some(Value::Table(b)), Value::Table(o)) if !WHOLE.contains(&path.as_str()) => {
                merge_into(b, o, &path, index, from)
            }
            _ => {
                base.insert(k.clone(), v.clone());
                mark(v, &path, index, from);
            }
        }
    }
}

/// Records that `index` set `path` and every key under it.
fn mark(v: &Value, path: &str, index: usize, from: &mut BTreeMap<String, usize>) {
    from.retain(|p, _| !(p == path || p.starts_with(&format!("{path}."))));
    from.insert(path.to_string(), index);
    if let Value::Table(t) = v {
        for (k, v) in t {
            mark(v, &format!("{path}.{k}"), index, from);
        }
    }
}

/// The file that set `field` (or its longest known prefix) in a merge.
pub fn setter(field: &str, from: &BTreeMap<String, usize>) -> Option<usize> {
    let mut f = field;
    loop {
        if let Some(i) = from.get(f) {
            return Some(*i);
        }
        f = &f[..f.rfind('.')?];
    }
}

/// The line (1-based) of the key path `path` in `text`, or of its longest prefix found.
pub fn line_of_key(text: &str, path: &str) -> Option<usize> {
    let doc = toml::de::DeTable::parse(text).ok()?;
    let mut table = doc.get_ref();
    let mut found = None;
    for seg in path.split('.') {
        let (k, v) = table.iter().find(|(k, _)| k.get_ref().as_ref() == seg)?;
        found = Some(k.span().start);
        match v.get_ref() {
            toml::de::DeValue::Table(t) => table = t,
            _ => break,
        }
    }
    found.map(|offset| text[..offset.min(text.len())].matches('\n').count() + 1)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn layer(id: &str, text: &str) -> Layer {
        Layer {
            origin: format!("{id}.toml"),
            text: text.into(),
            home: Home::Embedded,
            id: id.into(),
        }
    }

    fn merged(files: &[(&str, &str)]) -> (Table, BTreeMap<String, usize>) {
        let layers: Vec<(Layer, Table)> = files
            .iter()
            .map(|(id, t)| (layer(id, t), t.parse().unwrap()))
            .collect();
        merge(&layers).unwrap()
    }

    #[test]
    fn later_files_override_key_by_key_and_whole_tables_whole() {
        let (m, from) = merged(&[
            (
                "base",
                "[plant]\ndt = 0.001\ngravity = 9.81\n[task.reference]\nkind = \"circle\"\nradius = 2\n",
            ),
            ("child", "[plant]\ngravity = 9.0\n[task.reference]\nkind = \"line\"\n"),
        ]);
        let plant = m["plant"].as_table().unwrap();
        assert_eq!(plant["dt"].as_float(), Some(0.001));
        assert_eq!(plant["gravity"].as_float(), Some(9.0));
        let r = m["task"]["reference"].as_table().unwrap();
        assert_eq!(r.len(), 1, "the base's radius does not leak into the line");
        assert_eq!(setter("plant.dt", &from), Some(0));
        assert_eq!(setter("plant.gravity", &from), Some(1));
        assert_eq!(setter("task.reference.kind", &from), Some(1));
    }

    #[test]
    fn a_payload_table_starts_from_the_earlier_preset() {
        let (m, _) = merged(&[
            ("base", "[plant]\npayload_preset = \"experiment\"\n"),
            ("child", "[plant.payload]\nmass = 0.3\n"),
        ]);
        let p = m["plant"]["payload"].as_table().unwrap();
        assert_eq!(p["mass"].as_float(), Some(0.3));
        assert_eq!(
            p["length"].as_float(),
            Some(1.59),
            "the experiment's bar is kept"
        );
        assert!(!m["plant"]
            .as_table()
            .unwrap()
            .contains_key("payload_preset"));
    }

    #[test]
    fn a_world_drops_an_earlier_reference() {
        let (m, _) = merged(&[
            ("base", "[task.reference]\nkind = \"line\"\n"),
            ("child", "[task.world]\nmap = \"m.txt\"\n"),
        ]);
        let task = m["task"].as_table().unwrap();
        assert!(task.contains_key("world") && !task.contains_key("reference"));
    }

    #[test]
    fn cycles_and_depth_are_refused() {
        let open = |name: &str, _: &Layer| Ok(layer(name, &format!("extends = \"{name}\"\n")));
        let e = chain(layer("a", "extends = \"a\"\n"), &open).unwrap_err();
        assert!(e.to_string().contains("extends itself"), "{e}");
        let deep = |name: &str, _: &Layer| {
            let n: usize = name.parse().unwrap();
            Ok(layer(name, &format!("extends = \"{}\"\n", n + 1)))
        };
        let e = chain(layer("0", "extends = \"1\"\n"), &deep).unwrap_err();
        assert!(e.to_string().contains("more than 8 files deep"), "{e}");
    }

    #[test]
    fn extends_is_blanked_without_moving_lines() {
        let text = "extends = \"figure8\"\n[plant]\ndt = 0.002\n";
        let blank = without_extends(text);
        assert_eq!(blank.len(), text.len());
        assert!(!blank.contains("extends"));
        assert_eq!(line_of_key(&blank, "plant.dt"), Some(3));
        assert_eq!(line_of_key(text, "extends"), Some(1));
    }
}
