//! The settings that make a run the experiment it is, kept in
//! `<run dir>/run.json` when the run starts: the supervisor's, and every
//! parameter of the nodes that step, score and learn. A run started again
//! (to resume it, or to extend it with more episodes) must use the same
//! ones: its summary, bags and learner state would otherwise mix two
//! experiments (another episode length, slope, learning rate or servo gain
//! from some episode on) without a trace.

use std::collections::BTreeMap;
use std::path::Path;

use serde::{Deserialize, Serialize};
use serde_json::Value;

use crate::SupervisorConfig;

/// The file, in the run directory.
pub const FILE: &str = "run.json";

/// Parameters of the other nodes that say how a run is watched, kept or
/// scheduled, not what it does: `run_dir` follows the run directory, the
/// lockstep's `resend_timeout` and `status_every` change no result, and
/// `launch-scripts/learn.sh` sets the indicator's slice only where it places
/// it beside the supervisor.
pub const NOT_DEFINING: [&str; 5] = [
    "use_sim_time",
    "run_dir",
    "resend_timeout",
    "status_every",
    toddler_kit::sched::SCHED_SLICE,
];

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
    /// Every parameter of nao_sim, the learner and the stability indicator
    /// (their parameter services' answers), by node and name, but
    /// [`NOT_DEFINING`]. Empty in the run.json of an earlier version, which
    /// kept none; then not compared.
    #[serde(default)]
    pub nodes: BTreeMap<String, BTreeMap<String, Value>>,
}

impl RunSettings {
    pub fn of(cfg: &SupervisorConfig, mut nodes: BTreeMap<String, BTreeMap<String, Value>>) -> Self {
        for params in nodes.values_mut() {
            params.retain(|name, _| !NOT_DEFINING.contains(&name.as_str()));
        }
        RunSettings {
            seed: cfg.seed,
            episode_secs: cfg.episode_secs,
            control_period: cfg.control_period,
            slopes: cfg.schedule.slopes.clone(),
            episodes_per_slope: cfg.schedule.episodes_per_slope,
            advance_on_convergence: cfg.schedule.advance_on_convergence,
            friction: cfg.friction,
            nodes,
        }
    }

    /// Each setting that differs, as `name was → now` (`node.name` for
    /// another node's parameter; `none` where one side has no such
    /// parameter), by name.
    pub fn differences(&self, now: &RunSettings) -> Vec<String> {
        let fields = |s: &RunSettings| match serde_json::to_value(s) {
            Ok(Value::Object(mut m)) => {
                m.remove("nodes");
                m
            }
            _ => unreachable!("a struct serialises to an object"),
        };
        let flat = |s: &RunSettings| -> BTreeMap<String, Value> {
            s.nodes
                .iter()
                .flat_map(|(node, params)| params.iter().map(move |(k, v)| (format!("{node}.{k}"), v.clone())))
                .collect()
        };
        let now_fields = fields(now);
        let mut out: Vec<String> = fields(self)
            .into_iter()
            .filter(|(k, was)| now_fields.get(k) != Some(was))
            .map(|(k, was)| format!("{k} {was} → {}", now_fields[&k]))
            .collect();
        if !self.nodes.is_empty() {
            let (was, now) = (flat(self), flat(now));
            let none = Value::String("none".into());
            let names: std::collections::BTreeSet<&String> = was.keys().chain(now.keys()).collect();
            out.extend(names.into_iter().filter_map(|k| {
                let (a, b) = (was.get(k).unwrap_or(&none), now.get(k).unwrap_or(&none));
                (a != b).then(|| format!("{k} {a} → {b}"))
            }));
        }
        out
    }

    /// A run under way (`started`: it has summary rows, or the learner has
    /// decided an episode, which a stop can leave before its row) must go on
    /// with the settings it has in `run_dir`; the error says which differ and
    /// what to do. A run that has not decided anything takes the settings it
    /// is started with: nothing of it would be mixed with the new ones (an
    /// interrupted or aborted first episode keeps its bag, which says its own
    /// settings).
    pub fn check_or_write(run_dir: &Path, now: &RunSettings, started: bool) -> Result<(), String> {
        let path = run_dir.join(FILE);
        match std::fs::read_to_string(&path) {
            Ok(text) if started => {
                let was: RunSettings = serde_json::from_str(&text).map_err(|e| format!("{}: {e}", path.display()))?;
                let diff = was.differences(now);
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
            Ok(_) => Self::write(&path, now),
            // A new run, or one of an older version, which kept no settings.
            Err(e) if e.kind() == std::io::ErrorKind::NotFound => Self::write(&path, now),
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

    /// Parameters of the other nodes as their services give them.
    fn nodes(step_alpha: f64, kp: f64) -> BTreeMap<String, BTreeMap<String, Value>> {
        BTreeMap::from([
            (
                "learner".to_string(),
                BTreeMap::from([
                    ("step_alpha".to_string(), Value::from(step_alpha)),
                    ("run_dir".to_string(), Value::from("/some/where")),
                    ("theta_init".to_string(), Value::from(vec![0.0, 3.0])),
                ]),
            ),
            (
                "nao_sim".to_string(),
                BTreeMap::from([
                    ("kp".to_string(), Value::from(kp)),
                    ("resend_timeout".to_string(), Value::from(0.05)),
                ]),
            ),
        ])
    }

    fn settings(cfg: &SupervisorConfig) -> RunSettings {
        RunSettings::of(cfg, nodes(0.01, 40.0))
    }

    #[test]
    fn a_run_keeps_its_settings_and_refuses_others() {
        let dir = tempfile::tempdir().unwrap();
        let first = cfg(dir.path());
        RunSettings::check_or_write(dir.path(), &settings(&first), false).unwrap();
        let written: RunSettings =
            serde_json::from_str(&std::fs::read_to_string(dir.path().join(FILE)).unwrap()).unwrap();
        assert_eq!(written, settings(&first));
        assert!(
            !written.nodes["learner"].contains_key("run_dir")
                && !written.nodes["nao_sim"].contains_key("resend_timeout"),
            "{written:?}"
        );

        // The same experiment, with a larger cap and without recording, kept
        // elsewhere and re-sending sooner.
        let mut more = first.clone();
        more.schedule.max_episodes = 100;
        more.record = false;
        let mut elsewhere = nodes(0.01, 40.0);
        elsewhere
            .get_mut("learner")
            .unwrap()
            .insert("run_dir".into(), Value::from("/else"));
        elsewhere
            .get_mut("nao_sim")
            .unwrap()
            .insert("resend_timeout".into(), Value::from(0.2));
        RunSettings::check_or_write(dir.path(), &RunSettings::of(&more, elsewhere), true).unwrap();

        let mut other = first.clone();
        other.episode_secs = 5.0;
        other.schedule.slopes = vec![0.05];
        let e = RunSettings::check_or_write(dir.path(), &settings(&other), true).unwrap_err();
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
        // Another node's parameter, named with its node.
        let e = RunSettings::check_or_write(dir.path(), &RunSettings::of(&first, nodes(0.02, 40.0)), true).unwrap_err();
        assert!(e.contains("learner.step_alpha 0.01 → 0.02") && !e.contains("kp"), "{e}");
        let mut fewer = nodes(0.01, 40.0);
        fewer.remove("nao_sim");
        let e = RunSettings::check_or_write(dir.path(), &RunSettings::of(&first, fewer), true).unwrap_err();
        assert!(e.contains("nao_sim.kp 40.0 → \"none\""), "{e}");
        // Before its first decision a run takes the new settings.
        RunSettings::check_or_write(dir.path(), &settings(&other), false).unwrap();
        RunSettings::check_or_write(dir.path(), &settings(&other), true).unwrap();
    }

    /// A run.json of an earlier version has no `nodes`: the supervisor's
    /// settings are still compared, the other nodes' cannot be.
    #[test]
    fn an_earlier_run_json_without_node_parameters_is_compared_on_the_rest() {
        let dir = tempfile::tempdir().unwrap();
        let first = cfg(dir.path());
        let mut old = serde_json::to_value(settings(&first)).unwrap();
        old.as_object_mut().unwrap().remove("nodes");
        std::fs::write(dir.path().join(FILE), old.to_string()).unwrap();
        RunSettings::check_or_write(dir.path(), &RunSettings::of(&first, nodes(0.5, 1.0)), true).unwrap();
        let mut other = first.clone();
        other.friction = 0.5;
        let e = RunSettings::check_or_write(dir.path(), &settings(&other), true).unwrap_err();
        assert!(e.contains("friction 1.0 → 0.5") && !e.contains("learner"), "{e}");
    }

    #[test]
    fn an_unreadable_settings_file_is_an_error_naming_it() {
        let dir = tempfile::tempdir().unwrap();
        std::fs::write(dir.path().join(FILE), "{ not json").unwrap();
        let e = RunSettings::check_or_write(dir.path(), &settings(&cfg(dir.path())), true).unwrap_err();
        assert!(e.contains(FILE), "{e}");
    }
}
