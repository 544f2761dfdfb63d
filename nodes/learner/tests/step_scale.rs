//! SPEC 10.2–10.3: the normalised natural step does not care about the reward's
//! units; the paper's fixed α·w does.

mod common;

use common::{ToyRobot, run};
use toddler_learner::config::StepRule;
use toddler_learner::{Learner, LearnerConfig, PolicyDecision};

const EPISODES: u32 = 30;
const STEPS: usize = 40;

fn decisions(step: StepRule, reward_scale: f64) -> Vec<PolicyDecision> {
    let mut cfg = LearnerConfig::default();
    cfg.learning.step = step;
    let mut l = Learner::new(cfg, 42).unwrap();
    run(&mut l, &mut ToyRobot::new(reward_scale), 0, EPISODES, STEPS)
}

/// Largest relative difference between the policy parts θ1..θp2 of two θ sequences.
fn max_policy_difference(a: &[PolicyDecision], b: &[PolicyDecision]) -> f64 {
    a.iter()
        .zip(b)
        .flat_map(|(x, y)| (0..8).map(move |i| (x.theta[i] - y.theta[i]).abs() / (1.0 + x.theta[i].abs())))
        .fold(0.0, f64::max)
}

#[test]
fn normalised_step_theta_is_invariant_to_reward_scale() {
    let step = StepRule::Normalised { epsilon: 0.5 };
    let (a, b) = (decisions(step, 1.0), decisions(step, 1000.0));
    let updates = a.iter().filter(|d| d.accepted).count();
    assert!(updates >= 3, "only {updates} updates: the test would be vacuous");
    for (x, y) in a.iter().zip(&b) {
        assert_eq!(x.accepted, y.accepted);
    }
    let diff = max_policy_difference(&a, &b);
    assert!(diff < 1e-9, "θ differs by {diff}");
    // θ moved, and by the normalised amount.
    assert!(a.last().unwrap().theta[..8] != LearnerConfig::default().actor.initial_theta[..8]);
    // θ9 is a value weight in reward units: it scales with the reward.
    let last = a.iter().rev().find(|d| d.accepted).unwrap().episode as usize;
    assert!(
        (b[last].theta[8] / a[last].theta[8] / 1000.0 - 1.0).abs() < 1e-6,
        "{} {}",
        a[last].theta[8],
        b[last].theta[8]
    );
}

#[test]
fn paper_alpha_step_theta_depends_on_reward_scale() {
    let step = StepRule::Alpha { alpha: 0.01 };
    let (a, b) = (decisions(step, 1.0), decisions(step, 1000.0));
    let first = a.iter().position(|d| d.accepted).expect("an update happens");
    assert!(b[first].accepted);
    // The same w up to the factor 1000, so a step 1000 times longer.
    let (da, db) = (a[first].delta, b[first].delta);
    for i in 0..8 {
        if da[i] != 0.0 {
            assert!((db[i] / da[i] - 1000.0).abs() < 1e-6, "θ{i}: {} vs {}", da[i], db[i]);
        }
    }
    assert!(max_policy_difference(&a, &b) > 1e-3);
}
