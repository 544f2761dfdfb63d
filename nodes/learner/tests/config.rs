//! Configuration: both presets are valid, serde fills missing keys with defaults and
//! rejects unknown ones (so a node can build it from ROS parameters).

use toddler_learner::LearnerConfig;
use toddler_learner::config::{Directions, KneeChannel, RollMode, StepRule};

#[test]
fn presets_are_valid_and_differ_where_the_paper_is_printed_differently() {
    let (g, p) = (LearnerConfig::default(), LearnerConfig::paper());
    g.validate().unwrap();
    p.validate().unwrap();
    assert_eq!(g.cpg.substeps(), 10);
    assert_eq!(
        (g.cpg.directions, g.cpg.knee),
        (Directions::AppendixA1, KneeChannel::SwingHalf { gain: 0.5 })
    );
    assert_eq!(
        (p.cpg.directions, p.cpg.knee),
        (Directions::PaperA2, KneeChannel::PaperSum)
    );
    assert_eq!((g.cpg.roll.mode, p.cpg.roll.mode), (RollMode::Sway, RollMode::Mirror));
    assert_eq!(g.learning.step, StepRule::Normalised { epsilon: 0.5 });
    assert_eq!(p.learning.step, StepRule::Alpha { alpha: 0.01 });
    assert_eq!((g.learning.gar_window, p.learning.gar_window), (Some(10), None));
    assert_eq!(g.actor.initial_theta, [0.0, 0.0, 0.0, 0.0, 3.0, 3.0, 0.0, 0.0, 0.0]);
}

#[test]
fn serde_round_trip_partial_fill_and_unknown_keys() {
    let g = LearnerConfig::default();
    let text = serde_json::to_string(&g).unwrap();
    assert_eq!(serde_json::from_str::<LearnerConfig>(&text).unwrap(), g);

    let partial: LearnerConfig = serde_json::from_str(
        r#"{"cpg": {"output_strength": 0.2, "knee": {"swing_half": {"gain": 0.7}}},
            "learning": {"step": {"capped": {"alpha": 0.001, "cap": 0.02}}, "gar_window": null}}"#,
    )
    .unwrap();
    assert_eq!(partial.cpg.output_strength, 0.2);
    assert_eq!(partial.cpg.knee, KneeChannel::SwingHalf { gain: 0.7 });
    assert_eq!(
        partial.learning.step,
        StepRule::Capped {
            alpha: 0.001,
            cap: 0.02
        }
    );
    assert_eq!(partial.learning.gar_window, None);
    assert_eq!(partial.cpg.hopf, g.cpg.hopf);
    assert_eq!(partial.actor, g.actor);

    let typo = serde_json::from_str::<LearnerConfig>(r#"{"cpg": {"output_strenght": 0.2}}"#);
    assert!(typo.unwrap_err().to_string().contains("output_strenght"));
}

#[test]
fn invalid_timing_is_rejected() {
    let mut c = LearnerConfig::default();
    c.cpg.dt = 0.002;
    assert!(c.validate().is_err(), "dt above 1 ms");
    let mut c = LearnerConfig::default();
    c.cpg.control_period = 0.0105;
    assert!(c.validate().unwrap_err().to_string().contains("whole multiple"));
}
