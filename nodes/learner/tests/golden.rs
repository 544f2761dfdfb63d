//! Golden test: a fixed seed and a recorded (synthetic, generated here
//! deterministically) sensor sequence give the committed command sequence, for the
//! default configuration and the paper's. `UPDATE_GOLDEN=1 cargo test -p
//! toddler_learner --test golden` rewrites the files after an intended change.

use std::f64::consts::TAU;
use std::path::PathBuf;

use serde_json::json;
use toddler_learner::{Learner, LearnerConfig, SensorInput};

const SEED: u64 = 2013;
const STEPS: usize = 200;

/// A gait-like sample at step k (10 ms): legs in anti-phase at a 0.5 s period.
fn sample(k: usize) -> SensorInput {
    let p = TAU * k as f64 * 0.01 / 0.5;
    SensorInput {
        hip_pitch: [-0.45 + 0.12 * p.sin(), -0.45 - 0.12 * p.sin()],
        knee_pitch: [0.70 + 0.15 * (-p.sin()).max(0.0), 0.70 + 0.15 * p.sin().max(0.0)],
        ankle_pitch: [-0.35 + 0.05 * p.cos(), -0.35 - 0.05 * p.cos()],
        torso_pitch: 0.08 + 0.03 * (2.0 * p).sin(),
        contact: [p.sin() > -0.3, p.sin() < 0.3],
    }
}

fn commands(cfg: LearnerConfig) -> Vec<[f64; 12]> {
    let mut l = Learner::new(cfg, SEED).unwrap();
    l.begin_episode(0);
    (0..STEPS)
        .map(|k| {
            let (cmd, _) = l.on_sensors(&sample(k));
            l.on_reward(4.5);
            cmd.positions
        })
        .collect()
}

fn check(name: &str, cfg: LearnerConfig) {
    let file = PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .join("tests/golden")
        .join(format!("{name}.json"));
    let got = commands(cfg);
    if std::env::var_os("UPDATE_GOLDEN").is_some() {
        let doc = json!({ "seed": SEED, "steps": STEPS, "joints": toddler_learner::JOINT_NAMES, "positions": got });
        std::fs::write(&file, serde_json::to_string_pretty(&doc).unwrap() + "\n").unwrap();
        return;
    }
    let text = std::fs::read_to_string(&file)
        .unwrap_or_else(|e| panic!("{}: {e} (UPDATE_GOLDEN=1 creates it)", file.display()));
    let doc: serde_json::Value = serde_json::from_str(&text).unwrap();
    let want: Vec<[f64; 12]> = serde_json::from_value(doc["positions"].clone()).unwrap();
    assert_eq!(want.len(), got.len());
    for (k, (w, g)) in want.iter().zip(&got).enumerate() {
        for j in 0..12 {
            // Tolerance only for a different libm's last bits; any behaviour change is larger.
            assert!(
                (w[j] - g[j]).abs() <= 1e-12,
                "{name}: step {k}, joint {}: golden {} vs {}",
                toddler_learner::JOINT_NAMES[j],
                w[j],
                g[j]
            );
        }
    }
}

#[test]
fn default_configuration_commands_match_golden() {
    check("commands_default", LearnerConfig::default());
}

#[test]
fn paper_configuration_commands_match_golden() {
    check("commands_paper", LearnerConfig::paper());
}
