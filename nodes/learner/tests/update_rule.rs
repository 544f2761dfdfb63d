//! AR > GAR (SPEC 4 "Update rule"): below the running mean θ stays; K consecutive
//! failures converge; the cap stops; too few episodes never update.

mod common;

use common::{STAND, ToyRobot, run, run_episode};
use toddler_learner::config::LearningConfig;
use toddler_learner::update_rule::{Finish, Gate, UpdateRule};
use toddler_learner::{Learner, LearnerConfig, Reason, SensorInput};

fn cfg(window: Option<u32>, nrep: u32, k: u32) -> LearningConfig {
    LearningConfig {
        gar_window: window,
        episodes_per_evaluation: nrep,
        max_consecutive_failures: k,
        ..Default::default()
    }
}

#[test]
fn gate_follows_ar_against_gar_and_converges_after_k_failures() {
    let c = cfg(None, 1, 3);
    let mut rule = UpdateRule::default();
    for m in 1..=9 {
        let j = rule.judge(&c, 4.0, m);
        assert_eq!(j.gate, Gate::TooFewEpisodes, "episode {m}");
    }
    assert_eq!(rule.consecutive_failures(), 0, "too few episodes is not a failure");
    let j = rule.judge(&c, 4.5, 10);
    assert_eq!((j.gate, j.gar), (Gate::Passed, Some(4.0)));
    assert_eq!(rule.updates(), 1);
    // GAR is now (9·4 + 4.5)/10 = 4.05.
    let j = rule.judge(&c, 4.05, 11);
    assert_eq!(j.gate, Gate::Failed, "equal to GAR is not above it");
    assert_eq!(rule.judge(&c, 3.0, 12).gate, Gate::Failed);
    assert_eq!(rule.finish(), None);
    assert_eq!(rule.judge(&c, 2.0, 13).gate, Gate::Failed);
    assert_eq!(rule.consecutive_failures(), 3);
    assert_eq!(rule.finish(), Some(Finish::Converged));
}

#[test]
fn a_success_resets_the_failure_count() {
    let c = cfg(None, 1, 3);
    let mut rule = UpdateRule::default();
    for m in 1..=9 {
        rule.judge(&c, 4.0, m);
    }
    assert_eq!(rule.judge(&c, 4.5, 10).gate, Gate::Passed);
    assert_eq!(rule.judge(&c, 1.0, 11).gate, Gate::Failed);
    assert_eq!(rule.judge(&c, 1.0, 12).gate, Gate::Failed);
    assert_eq!(rule.judge(&c, 9.0, 13).gate, Gate::Passed);
    assert_eq!(rule.consecutive_failures(), 0);
}

#[test]
fn gar_window_uses_only_recent_evaluations() {
    let mut rule = UpdateRule::default();
    let c = cfg(Some(2), 1, 5);
    for (m, ar) in [5.0, 5.0, 5.0, 5.0, 5.0, 5.0, 5.0, 5.0, 1.0, 1.0]
        .into_iter()
        .enumerate()
    {
        rule.judge(&c, ar, m as u64 + 1);
    }
    assert_eq!(rule.gar(Some(2)), Some(1.0));
    assert_eq!(rule.gar(None), Some(4.2));
    // 2 > 1 = GAR of the last two; it would fail against the all-history 4.2.
    let j = rule.judge(&c, 2.0, 11);
    assert_eq!((j.gate, j.gar), (Gate::Passed, Some(1.0)));
}

#[test]
fn several_episodes_per_evaluation_are_averaged() {
    let mut rule = UpdateRule::default();
    let c = cfg(None, 2, 5);
    for m in 1..=8 {
        let j = rule.judge(&c, 4.0, m);
        assert_eq!(
            j.gate,
            if m % 2 == 1 {
                Gate::Evaluating
            } else {
                Gate::TooFewEpisodes
            }
        );
    }
    assert_eq!(rule.judge(&c, 6.0, 9).gate, Gate::Evaluating);
    // (6 + 2.2)/2 = 4.1 > 4.
    let j = rule.judge(&c, 2.2, 10);
    assert_eq!(j.gate, Gate::Passed);
    assert!((j.ar - 4.1).abs() < 1e-12);
}

#[test]
fn episode_cap_stops_learning() {
    let c = LearningConfig {
        max_episodes: 12,
        ..cfg(None, 1, 100)
    };
    let mut rule = UpdateRule::default();
    for m in 1..=11 {
        rule.judge(&c, 4.0, m);
        assert_eq!(rule.finish(), None);
    }
    rule.judge(&c, 4.0, 12);
    assert_eq!(rule.finish(), Some(Finish::EpisodeCap));
}

#[test]
fn step_decay_shrinks_later_updates() {
    let c = LearningConfig {
        step_decay: Some(5.0),
        ..cfg(None, 1, 100)
    };
    let mut rule = UpdateRule::default();
    for m in 1..=10 {
        rule.judge(&c, m as f64, m);
    }
    // Every evaluation so far beat its GAR from the 10th on: updates 1, 2, ...
    assert_eq!(rule.updates(), 1);
    assert_eq!(rule.step_scale(&c), 1.0);
    rule.judge(&c, 100.0, 11);
    assert_eq!(rule.step_scale(&c), 1.0 / 1.2);
    assert_eq!(rule.step_scale(&LearningConfig { step_decay: None, ..c }), 1.0);
}

#[test]
fn a_new_task_starts_convergence_gar_cap_and_step_decay_again() {
    let c = LearningConfig {
        step_decay: Some(5.0),
        max_episodes: 14,
        ..cfg(None, 1, 3)
    };
    let mut rule = UpdateRule::default();
    for m in 1..=9 {
        rule.judge(&c, 4.0, m);
    }
    assert_eq!(rule.judge(&c, 5.0, 10).gate, Gate::Passed);
    assert_eq!(rule.judge(&c, 6.0, 11).gate, Gate::Passed);
    assert!(rule.step_scale(&c) < 1.0, "the second update of a task is decayed");
    for m in 12..=14 {
        assert_eq!(rule.judge(&c, 1.0, m).gate, Gate::Failed);
    }
    assert_eq!(rule.finish(), Some(Finish::Converged));

    rule.new_task();
    assert_eq!(rule.finish(), None, "a new task is not converged");
    assert_eq!(rule.consecutive_failures(), 0);
    assert_eq!(rule.gar(None), None, "the GAR history starts again");
    assert_eq!(rule.updates(), 2, "the update count goes on");
    // The statistics carry over (15 episodes): the first evaluation of the task
    // has no GAR and fails, the next one beats it with its first update, undecayed.
    assert_eq!(rule.judge(&c, 2.0, 15).gate, Gate::Failed);
    let j = rule.judge(&c, 2.5, 16);
    assert_eq!((j.gate, j.gar), (Gate::Passed, Some(2.0)));
    assert_eq!(rule.step_scale(&c), 1.0);
    // The cap counts the task's episodes: 14 more from the new task on.
    for m in 17..=27 {
        rule.judge(&c, 100.0 + m as f64, m);
    }
    assert_eq!(rule.finish(), None, "13 episodes into the task");
    rule.judge(&c, 200.0, 28);
    assert_eq!(rule.finish(), Some(Finish::EpisodeCap));
}

/// Drives the learner with a reward the test chooses.
fn episode_with_reward(l: &mut Learner, index: u32, r: f64) -> toddler_learner::PolicyDecision {
    let s = SensorInput {
        hip_pitch: [STAND[2] + 0.05, STAND[8] - 0.05],
        knee_pitch: [STAND[3]; 2],
        ankle_pitch: [STAND[4]; 2],
        torso_pitch: 0.02,
        contact: [true, false],
    };
    l.begin_episode(index);
    for _ in 0..20 {
        l.on_sensors(&s);
        l.on_reward(r);
    }
    l.end_episode()
}

#[test]
fn learner_below_gar_leaves_theta_unchanged_and_above_it_moves() {
    let mut l = Learner::new(
        LearnerConfig {
            learning: cfg(None, 1, 2),
            ..Default::default()
        },
        1,
    )
    .unwrap();
    let theta0 = *l.theta();
    for i in 0..9 {
        let d = episode_with_reward(&mut l, i, 4.0 + 0.01 * i as f64);
        assert_eq!(d.reason, Reason::TooFewEpisodes, "episode {i}");
        assert!(!d.accepted);
        assert_eq!(d.delta, [0.0; 9]);
        assert_eq!(*l.theta(), theta0, "no update before M ≥ 10");
        assert!(d.fisher_rank <= i + 1, "rank {} with {} episodes", d.fisher_rank, i + 1);
    }
    let d = episode_with_reward(&mut l, 9, 1.0);
    assert_eq!(d.reason, Reason::ArNotAboveGar);
    assert_eq!(*l.theta(), theta0);
    assert_eq!(d.consecutive_failures, 1);
    let d = episode_with_reward(&mut l, 10, 9.0);
    assert_eq!(d.reason, Reason::Accepted);
    assert_ne!(*l.theta(), theta0);
    assert_eq!(d.theta, *l.theta());
    for (t, (t0, dt)) in l.theta().iter().zip(theta0.iter().zip(&d.delta)) {
        assert_eq!(*t, t0 + dt);
    }
    let theta1 = *l.theta();
    let d = episode_with_reward(&mut l, 11, 0.5);
    assert_eq!((d.reason, d.converged), (Reason::ArNotAboveGar, false));
    let d = episode_with_reward(&mut l, 12, 0.5);
    assert_eq!((d.reason, d.converged), (Reason::ArNotAboveGar, true));
    let d = episode_with_reward(&mut l, 13, 100.0);
    assert_eq!(d.reason, Reason::Finished, "θ frozen after convergence");
    assert_eq!(*l.theta(), theta1);
}

#[test]
fn a_new_slope_lets_a_converged_learner_learn_again_unless_told_to_continue() {
    use toddler_learner::config::SlopeChange;
    let converged = |rule: SlopeChange| {
        let mut c = LearnerConfig {
            learning: cfg(None, 1, 2),
            ..Default::default()
        };
        c.learning.slope_change = rule;
        let mut l = Learner::new(c, 1).unwrap();
        assert!(!l.set_slope(0.01), "the first slope is the first task, not a change");
        for i in 0..10 {
            episode_with_reward(&mut l, i, 4.0);
        }
        assert!(episode_with_reward(&mut l, 10, 1.0).converged);
        assert!(!l.set_slope(0.01), "the same slope again");
        assert_eq!(episode_with_reward(&mut l, 11, 9.0).reason, Reason::Finished);
        l
    };

    let mut l = converged(SlopeChange::NewTask);
    let theta = *l.theta();
    assert!(l.set_slope(0.02));
    let d = episode_with_reward(&mut l, 12, 3.0);
    assert_eq!((d.reason, d.gar, d.converged), (Reason::ArNotAboveGar, None, false));
    let d = episode_with_reward(&mut l, 13, 3.5);
    assert_eq!((d.reason, d.gar), (Reason::Accepted, Some(3.0)));
    assert_ne!(*l.theta(), theta, "θ learns on the new slope");

    let mut l = converged(SlopeChange::Continue);
    let theta = *l.theta();
    assert!(!l.set_slope(0.02));
    assert_eq!(episode_with_reward(&mut l, 12, 9.0).reason, Reason::Finished);
    assert_eq!(*l.theta(), theta, "one task per run: θ stays frozen");
}

#[test]
fn aborted_episodes_leave_no_trace() {
    let mut a = Learner::new(LearnerConfig::default(), 5).unwrap();
    let mut b = Learner::new(LearnerConfig::default(), 5).unwrap();
    let mut robot = ToyRobot::new(1.0);
    run(&mut a, &mut robot, 0, 3, 30);
    run(&mut b, &mut robot, 0, 3, 30);
    // b: one aborted episode, one with no reward.
    b.begin_episode(3);
    for _ in 0..10 {
        b.on_sensors(&robot.sensors());
        b.on_reward(1e6);
    }
    b.abort_episode();
    assert_eq!(b.end_episode().reason, Reason::NoEpisode);
    b.begin_episode(3);
    b.on_sensors(&robot.sensors());
    assert_eq!(b.end_episode().reason, Reason::NoRewards);
    assert_eq!(a.statistics(), b.statistics());
    let (da, db) = (
        run_episode(&mut a, &mut robot, 3, 30),
        run_episode(&mut b, &mut robot, 3, 30),
    );
    assert_eq!(da.gar, db.gar);
    assert_eq!(a.statistics().episodes(), b.statistics().episodes());
}

#[test]
fn min_episodes_of_zero_is_rejected_and_the_papers_one_is_allowed() {
    let mut c = LearnerConfig::default();
    c.learning.min_episodes = 0;
    let e = Learner::new(c.clone(), 0).err().expect("rejected");
    assert!(e.to_string().contains("min_episodes"), "{e}");
    c.learning.min_episodes = 1;
    assert!(Learner::new(c, 0).is_ok(), "the paper sets no minimum");
}

#[test]
fn a_planned_horizon_makes_an_early_fall_cost_its_lost_steps() {
    use toddler_learner::config::ArHorizon;
    let run = |horizon: ArHorizon, planned: Option<u32>| {
        let mut cfg = LearnerConfig::default();
        cfg.learning.ar_horizon = horizon;
        let mut l = Learner::new(cfg, 1).unwrap();
        l.begin_episode(0);
        if let Some(n) = planned {
            l.plan_episode_length(n);
        }
        // 30 steps of reward 4.5, then the episode ends (a fall).
        for _ in 0..30 {
            l.on_sensors(&toddler_learner::SensorInput {
                hip_pitch: [-0.45; 2],
                knee_pitch: [0.7; 2],
                ankle_pitch: [-0.35; 2],
                torso_pitch: 0.1,
                contact: [true; 2],
            });
            l.on_reward(4.5);
        }
        l.end_episode().ar
    };
    assert_eq!(
        run(ArHorizon::Lasted, Some(3000)),
        4.5,
        "the paper's mean over the steps it lasted"
    );
    assert!(
        (run(ArHorizon::Planned, Some(3000)) - 4.5 * 30.0 / 3000.0).abs() < 1e-12,
        "the 2970 lost steps count 0"
    );
    assert_eq!(
        run(ArHorizon::Planned, None),
        4.5,
        "no planned length: the steps it lasted"
    );
}
