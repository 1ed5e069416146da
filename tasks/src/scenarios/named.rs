//! The named scenarios: TOML files in `tasks/scenarios/` (also reachable as `scenarios/` at the
//! repository's top), compiled in so that they work from any folder, and read through the same
//! path as any scenario file ([`super::file`]). `figure8` (Simulation 1), `switch` (Simulation 2),
//! `noise1`..`noise3` (the table of disturbances and noise), `S` and `U` (the experiments'
//! trajectories with the experiment parameters, gains and leader force bounds), and two planning
//! scenarios (sec. VII): `obstacles` and `popup`.

use super::file::{self, Source};
use super::ScenarioSpec;
use crate::error::TaskError;
use std::path::Path;
use tandemlift_baselines::gains::GainChoice;

/// Every scenario name `by_name` accepts, in `tandemlift list`'s order.
pub const NAMES: &[&str] = &[
    "figure8",
    "switch",
    "noise1",
    "noise2",
    "noise3",
    "S",
    "U",
    "obstacles",
    "popup",
];

/// The named scenarios' files, in the order of [`NAMES`].
const FILES: [&str; 9] = [
    include_str!("../../scenarios/figure8.toml"),
    include_str!("../../scenarios/switch.toml"),
    include_str!("../../scenarios/noise1.toml"),
    include_str!("../../scenarios/noise2.toml"),
    include_str!("../../scenarios/noise3.toml"),
    include_str!("../../scenarios/S.toml"),
    include_str!("../../scenarios/U.toml"),
    include_str!("../../scenarios/obstacles.toml"),
    include_str!("../../scenarios/popup.toml"),
];

/// The files the named scenarios refer to, by the relative path they use.
const REFERRED: &[(&str, &[u8])] = &[(
    "../maps/obstacles38.txt",
    include_bytes!("../../maps/obstacles38.txt"),
)];

fn text_of(name: &str) -> Result<&'static str, TaskError> {
    NAMES
        .iter()
        .position(|n| *n == name)
        .map(|i| FILES[i])
        .ok_or_else(|| {
            TaskError::UnknownScenario(format!(
                "unknown scenario `{name}` (known: {}; or a path to a .toml file)",
                NAMES.join(", ")
            ))
        })
}

/// Whether `scenario` names a file rather than a named scenario.
pub fn is_path(scenario: &str) -> bool {
    scenario.ends_with(".toml")
}

/// A named scenario, flown with the default ([`GainChoice::Tuned`]) gains.
pub fn by_name(name: &str) -> Result<ScenarioSpec, TaskError> {
    by_name_with(name, GainChoice::default())
}

/// A named scenario or a scenario file (a path ending in `.toml`, which needs a `[task]`) flown
/// with the gain set `gains`.
pub fn by_name_with(name: &str, gains: GainChoice) -> Result<ScenarioSpec, TaskError> {
    if is_path(name) {
        return from_file(Path::new(name), gains);
    }
    let origin = format!("tasks/scenarios/{name}.toml");
    let parsed = file::parse(
        text_of(name)?,
        &origin,
        &Source::Embedded(REFERRED),
        name,
        gains,
    )?;
    parsed
        .spec
        .ok_or_else(|| TaskError::invalid("task", format!("{origin} has no [task]")))
}

/// The scenario of a file on disk, named by its path; its relative paths resolve against its
/// folder.
pub fn from_file(path: &Path, gains: GainChoice) -> Result<ScenarioSpec, TaskError> {
    let shown = path.display().to_string();
    let bytes = file::read_regular_file(path, file::MAX_SCENARIO_BYTES)
        .map_err(|e| TaskError::invalid("scenario", e))?;
    let text = String::from_utf8(bytes)
        .map_err(|_| TaskError::invalid("scenario", format!("{shown} is not UTF-8 text")))?;
    let dir = path.parent().unwrap_or(Path::new("."));
    let parsed = file::parse(&text, &shown, &Source::Disk(dir), &shown, gains)?;
    parsed.spec.ok_or_else(|| {
        TaskError::invalid(
            "scenario",
            format!("{shown} has no [task]: as a scenario it needs one (plant, sensors and disturbances alone go to scenario_file)"),
        )
    })
}

/// The one-line description of a named scenario (its file's `task.description`).
pub fn description(name: &str) -> Result<String, TaskError> {
    Ok(file::description_of(text_of(name)?))
}

#[cfg(test)]
mod tests {
    use super::*;
    use tandemlift_baselines::planning::Pose;

    #[test]
    fn every_name_builds() {
        for name in NAMES {
            let s = by_name(name).unwrap();
            s.env.validate().unwrap();
            s.reference.build().unwrap();
        }
        assert!(by_name("figure9")
            .unwrap_err()
            .to_string()
            .contains("figure9"));
    }

    #[test]
    fn planning_worlds_validate() {
        let mut s = by_name("popup").unwrap();
        let w = s.world.as_mut().unwrap();
        assert_eq!(w.popups.len(), 1);
        w.popups[0].max.x = w.popups[0].min.x - 1.0;
        assert!(w.validate().unwrap_err().to_string().contains("popups[0]"));
        let mut w = by_name("obstacles").unwrap().world.unwrap();
        w.start = Pose::new(-5.0, 1.0, 0.0);
        assert!(w
            .validate()
            .unwrap_err()
            .to_string()
            .contains("outside the map"));
    }

    #[test]
    fn noise_rows_carry_the_papers_variances() {
        let s = by_name("noise2").unwrap();
        assert_eq!(s.env.disturbance.leader_force.variance, 1.5);
        assert_eq!(s.env.disturbance.follower_force.variance, 0.5);
    }

    #[test]
    fn every_name_has_a_description_and_paths_read_files() {
        for name in NAMES {
            assert!(!description(name).unwrap().is_empty(), "{name}");
        }
        let dir = std::env::temp_dir().join(format!("tl-named-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let f = dir.join("mine.toml");
        std::fs::write(&f, NAMES_FILE_FIGURE8).unwrap();
        let from_disk = by_name(f.to_str().unwrap()).unwrap();
        let mut named = by_name("figure8").unwrap();
        named.name = f.display().to_string();
        assert_eq!(from_disk, named);
        std::fs::write(&f, "[plant]\npayload_preset = \"simulation\"\n").unwrap();
        let e = by_name(f.to_str().unwrap()).unwrap_err().to_string();
        assert!(e.contains("has no [task]"), "{e}");
        assert!(by_name("/no/such/file.toml").is_err());
        std::fs::remove_dir_all(&dir).unwrap();
    }

    #[test]
    fn the_held_out_set_builds() {
        let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("scenarios/heldout");
        let mut n = 0;
        for entry in std::fs::read_dir(&dir).unwrap() {
            let p = entry.unwrap().path();
            if p.extension().is_some_and(|e| e == "toml") {
                let s = from_file(&p, GainChoice::default()).unwrap();
                s.reference.build().unwrap();
                n += 1;
            }
        }
        assert_eq!(n, 3);
    }

    const NAMES_FILE_FIGURE8: &str = include_str!("../../scenarios/figure8.toml");
}
