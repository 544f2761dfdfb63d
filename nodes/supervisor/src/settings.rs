//! The settings that make a run the experiment it is, kept in
//! `<run dir>/run.json` when the run starts. A run started again (to resume
//! it, or to extend it with more episodes) must use the same ones: its
//! summary, bags and learner state would otherwise mix two experiments
//! (another episode length or slope from some episode on) without a trace.

use std::path::Path;

use serde::{Deserialize, Serialize};
use serde_json::Value;

use crate::SupervisorConfig;

/// The file, in the run directory.
pub const FILE: &str = "run.json";

/// The experiment-defining parameters, named as the supervisor's. Not here:
/// `episodes` (a larger cap extends a run), `record`, `episode_timeout` and
/// `progress` (how a run is watched, not what it does).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct RunSettings {
    pub seed: u64,
    pub episode_secs: f64,
    pub control_period: f64,
    pub slopes: Vec<f64>,
    pub episodes_per_slope: u32,
    pub advance_on_convergence: bool,
    pub friction: f64,
}

impl RunSettings {
    pub fn of(cfg: &SupervisorConfig) -> Self {
        RunSettings {
            seed: cfg.seed,
            episode_secs: cfg.episode_secs,
            control_period: cfg.control_period,
            slopes: cfg.schedule.slopes.clone(),
            episodes_per_slope: cfg.schedule.episodes_per_slope,
            advance_on_convergence: cfg.schedule.advance_on_convergence,
            friction: cfg.friction,
        }
    }

    /// Each setting that differs, as `name was → now`, by name.
    pub fn differences(&self, now: &RunSettings) -> Vec<String> {
        let fields = |s: &RunSettings| match serde_json::to_value(s) {
            Ok(Value::Object(m)) => m,
            _ => unreachable!("a struct serialises to an object"),
        };
        let now = fields(now);
        fields(self)
            .into_iter()
            .filter(|(k, was)| now.get(k) != Some(was))
            .map(|(k, was)| format!("{k} {was} → {}", now[&k]))
            .collect()
    }

    /// A run that has finished episodes (`done`) must go on with the
    /// settings it has in `run_dir`; the error says which differ and what to
    /// do. A run without any takes the settings it is started with: it has
    /// no summary row the new ones would be mixed with (an interrupted or
    /// aborted first episode keeps its bag, which says its own settings).
    pub fn check_or_write(run_dir: &Path, cfg: &SupervisorConfig, done: usize) -> Result<(), String> {
        let path = run_dir.join(FILE);
        let now = RunSettings::of(cfg);
        match std::fs::read_to_string(&path) {
            Ok(text) if done > 0 => {
                let was: RunSettings = serde_json::from_str(&text).map_err(|e| format!("{}: {e}", path.display()))?;
                let diff = was.differences(&now);
                if diff.is_empty() {
                    return Ok(());
                }
                Err(format!(
                    "run {} was started with other settings ({}); going on with these would mix two \
                     experiments in one run: give the same settings (a larger --episodes extends it), \
                     or start a new run (learn.sh --run-id or --bags; parameters run_id, bags_dir)",
                    run_dir.display(),
                    diff.join(", ")
                ))
            }
            Ok(_) => Self::write(&path, &now),
            // A new run, or one of an older version, which kept no settings.
            Err(e) if e.kind() == std::io::ErrorKind::NotFound => Self::write(&path, &now),
            Err(e) => Err(format!("{}: {e}", path.display())),
        }
    }

    fn write(path: &Path, settings: &RunSettings) -> Result<(), String> {
        let text = serde_json::to_string_pretty(settings).expect("settings serialise") + "\n";
        // Written whole or not at all: a half file would stop every later
        // start of the run.
        let part = path.with_extension("json.part");
        std::fs::write(&part, text)
            .and_then(|()| std::fs::rename(&part, path))
            .map_err(|e| format!("{}: {e}", path.display()))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::Schedule;

    fn cfg(dir: &Path) -> SupervisorConfig {
        SupervisorConfig {
            run_id: "r".into(),
            bags_dir: dir.to_path_buf(),
            seed: 1,
            schedule: Schedule {
                slopes: vec![0.0],
                episodes_per_slope: 0,
                advance_on_convergence: true,
                max_episodes: 3,
            },
            episode_secs: 30.0,
            control_period: 0.01,
            friction: 1.0,
            record: true,
            episode_timeout: 10.0,
            progress: false,
        }
    }

    #[test]
    fn a_run_keeps_its_settings_and_refuses_others() {
        let dir = tempfile::tempdir().unwrap();
        let first = cfg(dir.path());
        RunSettings::check_or_write(dir.path(), &first, 0).unwrap();
        let written: RunSettings =
            serde_json::from_str(&std::fs::read_to_string(dir.path().join(FILE)).unwrap()).unwrap();
        assert_eq!(written, RunSettings::of(&first));

        // The same experiment, with a larger cap and without recording.
        let mut more = first.clone();
        more.schedule.max_episodes = 100;
        more.record = false;
        RunSettings::check_or_write(dir.path(), &more, 1).unwrap();

        let mut other = first.clone();
        other.episode_secs = 5.0;
        other.schedule.slopes = vec![0.05];
        let e = RunSettings::check_or_write(dir.path(), &other, 1).unwrap_err();
        assert!(
            e.contains("episode_secs 30.0 → 5.0") && e.contains("slopes [0.0] → [0.05]"),
            "{e}"
        );
        assert!(!e.contains("seed") && !e.contains("friction"), "only what differs: {e}");
        assert_eq!(
            std::fs::read_to_string(dir.path().join(FILE)).unwrap(),
            serde_json::to_string_pretty(&written).unwrap() + "\n",
            "a refused start leaves the run's settings as they were"
        );
        // Before its first finished episode a run takes the new settings.
        RunSettings::check_or_write(dir.path(), &other, 0).unwrap();
        RunSettings::check_or_write(dir.path(), &other, 1).unwrap();
    }

    #[test]
    fn an_unreadable_settings_file_is_an_error_naming_it() {
        let dir = tempfile::tempdir().unwrap();
        std::fs::write(dir.path().join(FILE), "{ not json").unwrap();
        let e = RunSettings::check_or_write(dir.path(), &cfg(dir.path()), 1).unwrap_err();
        assert!(e.contains(FILE), "{e}");
    }
}
