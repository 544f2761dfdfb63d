//! The indicator's lockstep behaviour: one answer per stamp, cached answers
//! for re-sent samples, nothing outside an episode, a summary at its end.

use toddler_msgs::ros::{Header, Imu, Time, Vector3};
use toddler_msgs::{EpisodeEvent, GroundTruth};
use toddler_stability::IndicatorConfig;
use toddler_stability::node::{IndicatorNode, Part};

fn imu(k: u64, ax: f64) -> Part {
    Part::Imu(Imu {
        header: Header::new(Time::from_nanos(k * 10_000_000), "torso"),
        linear_acceleration: Vector3 { x: ax, y: 0.0, z: 9.81 },
        ..Default::default()
    })
}

fn truth(k: u64, dist: f64) -> Part {
    Part::Truth(GroundTruth {
        header: Header::new(Time::from_nanos(k * 10_000_000), "world"),
        com_height: 0.27,
        distance: dist,
        ..Default::default()
    })
}

fn event(episode: u32, phase: u8, stamp_k: u64) -> EpisodeEvent {
    EpisodeEvent {
        header: Header::new(Time::from_nanos(stamp_k * 10_000_000), ""),
        episode,
        phase,
        ..Default::default()
    }
}

/// The supervisor's END after `steps` steps (stamped with the last one).
fn end(episode: u32, steps: u32) -> EpisodeEvent {
    EpisodeEvent {
        steps,
        ..event(episode, EpisodeEvent::PHASE_END, steps.saturating_sub(1) as u64)
    }
}

#[test]
fn samples_before_the_episode_starts_are_not_answered() {
    let mut n = IndicatorNode::new(IndicatorConfig::default());
    assert!(n.on_part(imu(0, 0.0)).is_none());
    assert!(n.on_part(truth(0, 0.0)).is_none());
    n.on_event(&event(0, EpisodeEvent::PHASE_START, 0));
    assert!(n.on_part(truth(0, 0.0)).is_none(), "half a step");
    let r = n.on_part(imu(0, 0.0)).expect("both halves of step 0");
    assert_eq!((r.step, r.r), (0, 5.0));
}

#[test]
fn a_resent_step_gets_the_cached_answer_and_is_not_counted_twice() {
    let mut n = IndicatorNode::new(IndicatorConfig::default());
    n.on_event(&event(3, EpisodeEvent::PHASE_START, 0));
    n.on_part(imu(0, 0.0));
    let first = n.on_part(truth(0, 0.0)).unwrap();
    let again = n.on_part(imu(0, 0.0)).expect("re-sent imu: answer again");
    assert_eq!(again, first);
    assert!(n.on_part(truth(0, 0.0)).is_none(), "one repeat per re-sent step");
    n.on_part(imu(1, 0.0));
    let r1 = n.on_part(truth(1, 0.5)).unwrap();
    assert_eq!((r1.step, r1.r_distance), (1, 1.0));
    let summary = n.on_event(&end(3, 2)).expect("summary at the end");
    assert_eq!((summary.episode, summary.steps), (3, 2));
    assert!((summary.ar - 5.5).abs() < 1e-12);
    assert_eq!(summary.rewards, vec![first.r, r1.r], "each step once");
    assert!(
        n.on_event(&end(3, 2)).is_none(),
        "a replayed END is not summarised twice"
    );
}

#[test]
fn a_fall_ends_scoring_and_an_abort_discards_the_episode() {
    let cfg = IndicatorConfig::paper();
    let mut n = IndicatorNode::new(cfg);
    n.on_event(&event(0, EpisodeEvent::PHASE_START, 0));
    n.on_part(imu(0, 9.8));
    let r = n.on_part(truth(0, 0.0)).unwrap();
    assert!(r.fell && r.fall_reason == "acc_x");
    n.on_part(imu(1, 0.0));
    assert!(n.on_part(truth(1, 0.0)).is_none(), "nothing after the fall");
    n.on_event(&event(0, EpisodeEvent::PHASE_ABORT, 0));
    assert!(n.on_event(&end(0, 1)).is_none(), "aborted: no summary");
    n.on_event(&event(1, EpisodeEvent::PHASE_START, 0));
    n.on_part(imu(0, 0.0));
    assert_eq!(n.on_part(truth(0, 0.0)).unwrap().episode, 1);
}

/// A restarted indicator gets the episode's START (and maybe its END) from
/// the transient-local history: it must neither score the episode from the
/// middle (its reference height would be wrong) nor summarise what it did
/// not score, since the learner learns from the summary.
#[test]
fn an_indicator_that_joins_an_episode_under_way_neither_scores_nor_summarises_it() {
    let mut n = IndicatorNode::new(IndicatorConfig::default());
    n.on_event(&event(2, EpisodeEvent::PHASE_START, 0));
    n.on_part(imu(5, 0.0));
    assert!(n.on_part(truth(5, 0.0)).is_none(), "step 5 first: not answered");
    assert!(n.on_event(&end(2, 40)).is_none(), "scored 0 of 40 steps: no summary");
    // The supervisor's retry of the episode is scored from its first sample.
    n.on_event(&event(2, EpisodeEvent::PHASE_START, 0));
    n.on_part(imu(0, 0.0));
    assert_eq!(n.on_part(truth(0, 0.0)).map(|r| r.step), Some(0));
    n.on_part(imu(1, 0.0));
    assert!(n.on_part(truth(1, 0.0)).is_some());
    assert!(n.on_event(&end(2, 3)).is_none(), "2 of 3 steps scored: no summary");
}

/// A retry is the next attempt: its START begins the scoring again even if
/// the ABORT of the earlier attempt was missed, END of the earlier attempt is
/// not the retry's, and the summary names the attempt it scored.
#[test]
fn a_retry_is_scored_and_summarised_as_its_own_attempt() {
    let attempt = |a: u32, ev: EpisodeEvent| EpisodeEvent { attempt: a, ..ev };
    let mut n = IndicatorNode::new(IndicatorConfig::default());
    n.on_event(&attempt(0, event(4, EpisodeEvent::PHASE_START, 0)));
    for k in 0..2 {
        n.on_part(imu(k, 0.0));
        assert!(n.on_part(truth(k, 0.0)).is_some());
    }
    n.on_event(&attempt(1, event(4, EpisodeEvent::PHASE_START, 0)));
    n.on_part(imu(0, 0.0));
    assert_eq!(n.on_part(truth(0, 0.0)).map(|r| r.step), Some(0), "scored anew");
    assert!(n.on_event(&attempt(0, end(4, 1))).is_none(), "attempt 0's END");
    let s = n.on_event(&attempt(1, end(4, 1))).expect("the retry's summary");
    assert_eq!((s.episode, s.attempt, s.steps, s.rewards.len()), (4, 1, 1, 1));
}
