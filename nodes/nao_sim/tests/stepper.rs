//! The simulator's lockstep: one step per pair of answers, re-sends on
//! timeout, late/duplicate answers ignored, idempotent resets, bad commands
//! counted and never applied.

use std::convert::Infallible;
use std::time::{Duration, Instant};

use toddler_msgs::ros::{Header, JointState, Time};
use toddler_msgs::{ResetRequest, StepReward};
use toddler_nao_sim::stepper::Progress;
use toddler_nao_sim::{StepMessages, Stepper};
use toddler_sim::{NaoSim, SimConfig};

fn stepper(resend: Duration) -> Stepper {
    let sim = NaoSim::from_urdf_str(NaoSim::default_urdf(), SimConfig::default()).unwrap();
    Stepper::new(sim, NaoSim::default_urdf(), resend, 0.0, 2).unwrap()
}

fn reset_req(episode: u32, attempt: u32, max_steps: u32, start_s: u64) -> ResetRequest {
    ResetRequest {
        slope: 0.0,
        friction: 1.0,
        seed: 1,
        episode,
        attempt,
        max_steps,
        start: Time {
            sec: start_s as i32,
            nanosec: 0,
        },
    }
}

fn cmd(stamp: Time, names: &[&str], pos: &[f64]) -> JointState {
    JointState {
        header: Header::new(stamp, ""),
        name: names.iter().map(|s| s.to_string()).collect(),
        position: pos.to_vec(),
        ..Default::default()
    }
}

fn reward(stamp: Time, fell: bool) -> StepReward {
    StepReward {
        header: Header::new(stamp, ""),
        fell,
        ..Default::default()
    }
}

/// Collects what the stepper publishes.
fn sink(out: &mut Vec<StepMessages>) -> impl FnMut(&StepMessages) -> Result<(), Infallible> + '_ {
    |m| {
        out.push(m.clone());
        Ok(())
    }
}

#[test]
fn sends_the_next_sample_only_when_both_answers_for_the_current_stamp_arrived() {
    let mut st = stepper(Duration::from_secs(60));
    let mut sent = Vec::new();
    let (resp, fresh) = st.reset(&reset_req(0, 0, 3, 31));
    assert!(resp.success && fresh);
    assert_eq!(resp.stamp, Time { sec: 31, nanosec: 0 });
    let now = Instant::now();
    st.start(now, sink(&mut sent)).unwrap();
    assert_eq!(sent.len(), 1);
    let t0 = sent[0].clock.clock;
    assert_eq!(t0, Time { sec: 31, nanosec: 0 }, "the run's timeline: episode start");
    for m in [
        &sent[0].joint_states.header.stamp,
        &sent[0].imu.header.stamp,
        &sent[0].ground_truth.header.stamp,
    ] {
        assert_eq!(*m, t0);
    }
    assert_eq!(sent[0].joint_states.name.len(), 26);
    // Only the command: wait.
    assert_eq!(
        st.on_command(cmd(t0, &[], &[]), now, sink(&mut sent)).unwrap(),
        Progress::Waiting
    );
    // A late reward of another stamp is not this step's.
    assert_eq!(
        st.on_reward(reward(Time { sec: 30, nanosec: 0 }, false), now, sink(&mut sent))
            .unwrap(),
        Progress::Waiting
    );
    match st.on_reward(reward(t0, false), now, sink(&mut sent)).unwrap() {
        Progress::Stepped(Some(status)) => assert_eq!(status.header.stamp, t0, "status of the completed step 0"),
        other => panic!("step 0 completes with a status (every 2 steps), got {other:?}"),
    }
    assert_eq!(sent.len(), 2);
    let t1 = sent[1].clock.clock;
    assert_eq!(t1.as_nanos() - t0.as_nanos(), 10_000_000);
    // A duplicate answer for step 0 changes nothing.
    assert_eq!(
        st.on_command(cmd(t0, &[], &[]), now, sink(&mut sent)).unwrap(),
        Progress::Waiting
    );
    st.on_command(cmd(t1, &[], &[]), now, sink(&mut sent)).unwrap();
    st.on_reward(reward(t1, false), now, sink(&mut sent)).unwrap();
    let t2 = sent[2].clock.clock;
    st.on_reward(reward(t2, false), now, sink(&mut sent)).unwrap();
    match st.on_command(cmd(t2, &[], &[]), now, sink(&mut sent)).unwrap() {
        Progress::Ended(status) => {
            assert_eq!(status.header.stamp, t2, "max_steps = 3: the third step is the last");
            assert_eq!(st.stale_answers(), 2, "the late reward and the late duplicate command");
        }
        other => panic!("expected the end, got {other:?}"),
    }
    assert_eq!(sent.len(), 3);
    assert!(!st.running());
}

#[test]
fn an_unanswered_sample_is_sent_again_after_the_timeout() {
    let mut st = stepper(Duration::from_millis(10));
    let mut sent = Vec::new();
    st.reset(&reset_req(0, 0, 10, 0));
    let t = Instant::now();
    st.start(t, sink(&mut sent)).unwrap();
    assert!(!st.poll(t + Duration::from_millis(5), sink(&mut sent)).unwrap());
    assert!(st.poll(t + Duration::from_millis(11), sink(&mut sent)).unwrap());
    assert_eq!(sent.len(), 2);
    assert_eq!(sent[0], sent[1], "a re-send repeats the very same sample");
}

#[test]
fn a_repeated_reset_request_is_answered_without_resetting_again() {
    let mut st = stepper(Duration::from_secs(60));
    let mut sent = Vec::new();
    let (first, fresh) = st.reset(&reset_req(4, 0, 10, 0));
    assert!(fresh);
    let t = Instant::now();
    st.start(t, sink(&mut sent)).unwrap();
    let t0 = sent[0].clock.clock;
    st.on_command(cmd(t0, &[], &[]), t, sink(&mut sent)).unwrap();
    st.on_reward(reward(t0, false), t, sink(&mut sent)).unwrap();
    let (again, fresh) = st.reset(&reset_req(4, 0, 10, 0));
    assert_eq!((again, fresh), (first, false));
    assert_eq!(st.step(), Some(1), "the episode went on");
    let (_, fresh) = st.reset(&reset_req(4, 1, 10, 0));
    assert!(fresh, "a new attempt resets");
    assert_eq!(st.step(), Some(0));
    let (bad, fresh) = st.reset(&ResetRequest {
        slope: f64::NAN,
        ..reset_req(5, 0, 10, 0)
    });
    assert!(!bad.success && !fresh && bad.message.contains("slope"));
    // A refusal names what is wrong, and only that.
    let (bad, _) = st.reset(&reset_req(5, 0, 0, 0));
    assert_eq!(bad.message, "invalid reset: max_steps 0 (must be > 0)");
    let (bad, _) = st.reset(&ResetRequest {
        slope: 0.6,
        friction: -1.0,
        ..reset_req(5, 0, 10, 0)
    });
    assert_eq!(
        bad.message,
        "invalid reset: slope 0.6 (must be within ±0.5 rad), friction -1 (must be >= 0)"
    );
    assert_eq!(st.step(), Some(0), "a refused reset leaves the episode as it was");
}

#[test]
fn a_fall_ends_the_episode_and_garbage_commands_are_counted_not_applied() {
    let mut st = stepper(Duration::from_secs(60));
    let mut sent = Vec::new();
    st.reset(&reset_req(0, 0, 1000, 0));
    let t = Instant::now();
    st.start(t, sink(&mut sent)).unwrap();
    let garbage = [
        cmd(sent[0].clock.clock, &["LHipPitch"], &[f64::NAN]),
        cmd(sent[0].clock.clock, &["NoSuchJoint"], &[0.0]),
        cmd(sent[0].clock.clock, &["LHipPitch", "RHipPitch"], &[0.0]),
        cmd(sent[0].clock.clock, &["LHipPitch", "LHipPitch"], &[0.1, 0.2]),
        cmd(sent[0].clock.clock, &["LHipPitch"], &[9.0]),
    ];
    for (k, g) in garbage.into_iter().enumerate() {
        let stamp = sent[k].clock.clock;
        let g = JointState {
            header: Header::new(stamp, ""),
            ..g
        };
        st.on_command(g, t, sink(&mut sent)).unwrap();
        st.on_reward(reward(stamp, false), t, sink(&mut sent)).unwrap();
    }
    let stamp = sent[5].clock.clock;
    st.on_command(cmd(stamp, &["LHipPitch"], &[0.1]), t, sink(&mut sent))
        .unwrap();
    let status = match st.on_reward(reward(stamp, true), t, sink(&mut sent)).unwrap() {
        Progress::Ended(s) => s,
        other => panic!("a fall ends the episode, got {other:?}"),
    };
    assert_eq!(
        (
            status.rejected_non_finite,
            status.rejected_unknown_joint,
            status.rejected_length_mismatch,
            status.rejected_duplicate_joint,
            status.rejected_out_of_range
        ),
        (1, 1, 1, 1, 1),
        "9 rad is outside LHipPitch's limits: rejected, not clamped"
    );
    assert_eq!(status.commands_applied, 1, "only the valid command is applied");
    // The robot still stands on its StandInit targets after the garbage.
    let last = sent.last().unwrap();
    assert!(last.ground_truth.tilt < 0.15);
}

#[test]
fn step_wall_time_runs_from_a_steps_start_to_its_answers_complete() {
    let mut st = stepper(Duration::from_millis(50));
    let mut sent = Vec::new();
    let t = Instant::now();
    let at = |ms: u64| t + Duration::from_millis(ms);
    assert_eq!(st.step_wall().steps, 0);
    st.reset(&reset_req(0, 0, 3, 0));
    st.start(at(0), sink(&mut sent)).unwrap();
    // Step 0: the command after 3 ms, a re-send at 50 ms, the reward at 70 ms.
    let s0 = sent[0].clock.clock;
    st.on_command(cmd(s0, &[], &[]), at(3), sink(&mut sent)).unwrap();
    assert!(st.poll(at(50), sink(&mut sent)).unwrap());
    assert_eq!(st.step_wall().steps, 0, "a step counts once both answers are in");
    st.on_reward(reward(s0, false), at(70), sink(&mut sent)).unwrap();
    // Step 1 starts when step 0's answers were complete: 2 ms.
    let s1 = sent.last().unwrap().clock.clock;
    st.on_reward(reward(s1, false), at(71), sink(&mut sent)).unwrap();
    st.on_command(cmd(s1, &[], &[]), at(72), sink(&mut sent)).unwrap();
    // The last step (max_steps 3) counts too: 4 ms.
    let s2 = sent.last().unwrap().clock.clock;
    st.on_command(cmd(s2, &[], &[]), at(75), sink(&mut sent)).unwrap();
    assert!(matches!(
        st.on_reward(reward(s2, false), at(76), sink(&mut sent)).unwrap(),
        Progress::Ended(_)
    ));
    // The pause before the next episode is not a step: its first one runs from start().
    st.reset(&reset_req(1, 0, 3, 10));
    st.start(at(1000), sink(&mut sent)).unwrap();
    let s3 = sent.last().unwrap().clock.clock;
    st.on_command(cmd(s3, &[], &[]), at(1001), sink(&mut sent)).unwrap();
    st.on_reward(reward(s3, false), at(1001), sink(&mut sent)).unwrap();
    let w = st.step_wall();
    assert_eq!(w.steps, 4);
    // 1, 2, 4 and 70 ms, to the histogram's 3 significant digits.
    let near = |us: u64, ms: u64| us.abs_diff(ms * 1000) <= ms; // 0.1 %
    assert!(near(w.max_us, 70), "max {w:?}");
    assert!(near(w.p50_us, 2), "median {w:?}");
    assert!(near(w.p99_us, 70), "p99 {w:?}");
    assert!(w.to_string().starts_with("step wall time p50 "), "{w}");
}

/// `tf_static`: every fixed URDF joint once, then world → ground at the
/// slope of the last reset (a rotation about y by −slope: +x uphill), all
/// stamped 0.
#[test]
fn tf_static_holds_the_fixed_joints_and_the_ground_at_the_reset_slope() {
    let urdf = urdf_rs::read_from_string(NaoSim::default_urdf()).unwrap();
    let fixed: Vec<&str> = urdf
        .joints
        .iter()
        .filter(|j| matches!(j.joint_type, urdf_rs::JointType::Fixed))
        .map(|j| j.child.link.as_str())
        .collect();
    assert!(!fixed.is_empty());
    let mut st = stepper(Duration::from_secs(60));
    for (episode, slope) in [0.0, 0.05, -0.08].into_iter().enumerate() {
        let (resp, fresh) = st.reset(&ResetRequest {
            slope,
            ..reset_req(episode as u32, 0, 10, 0)
        });
        assert!(resp.success && fresh);
        let tf = st.tf_static();
        let children: Vec<&str> = tf.transforms.iter().map(|t| t.child_frame_id.as_str()).collect();
        assert_eq!(children[..children.len() - 1], fixed[..], "slope {slope}");
        let g = tf.transforms.last().unwrap();
        assert_eq!(
            (g.header.frame_id.as_str(), g.child_frame_id.as_str()),
            ("world", "ground")
        );
        let q = &g.transform.rotation;
        let half = -slope / 2.0;
        assert!(
            (q.y - half.sin()).abs() < 1e-12 && (q.w - half.cos()).abs() < 1e-12 && q.x == 0.0 && q.z == 0.0,
            "slope {slope}: {q:?}"
        );
        assert!(tf.transforms.iter().all(|t| t.header.stamp == Time::default()));
    }
}

/// The next period is simulated as soon as the command is in, and sent once
/// the reward is: whichever answer comes first, the samples and statuses are
/// the same, also after a fall that drops a period simulated ahead (its
/// physics steps are not counted) and in the episode after it.
#[test]
fn the_order_of_the_answers_changes_no_sample_and_no_status() {
    let run = |command_first: bool| {
        let mut st = stepper(Duration::from_secs(60));
        let (mut sent, mut statuses) = (Vec::new(), Vec::new());
        let t = Instant::now();
        for (episode, steps, fall_at) in [(0, 40, Some(7)), (1, 6, None)] {
            st.reset(&reset_req(episode, 0, steps, 100 * u64::from(episode)));
            st.start(t, sink(&mut sent)).unwrap();
            for k in 0..steps {
                let stamp = sent.last().unwrap().clock.clock;
                let c = cmd(stamp, &["LHipPitch"], &[0.02 * f64::from(k)]);
                let r = reward(stamp, fall_at == Some(k));
                let progress = if command_first {
                    assert_eq!(st.on_command(c, t, sink(&mut sent)).unwrap(), Progress::Waiting);
                    st.on_reward(r, t, sink(&mut sent)).unwrap()
                } else {
                    assert_eq!(st.on_reward(r, t, sink(&mut sent)).unwrap(), Progress::Waiting);
                    st.on_command(c, t, sink(&mut sent)).unwrap()
                };
                match progress {
                    Progress::Stepped(s) => statuses.extend(s),
                    Progress::Ended(s) => {
                        statuses.push(s);
                        break;
                    }
                    Progress::Waiting => panic!("both answers were in at step {k}"),
                }
            }
        }
        (sent, statuses)
    };
    let (sent, statuses) = run(true);
    assert_eq!(
        sent.len(),
        8 + 6,
        "episode 0 falls at its step 7, episode 1 runs 6 steps"
    );
    let last = statuses.last().unwrap();
    // 2 physics steps a control period: 7 + 5 periods, none simulated ahead of the fall.
    assert_eq!(last.physics_steps, 2 * (7 + 5), "{statuses:?}");
    assert_eq!(run(false), (sent, statuses));
}

/// The command alone runs the next period's physics (once, whatever comes
/// again); its sample waits for the reward, so a re-send meanwhile repeats
/// step k's. A retry's reset drops that period as a fall does: its physics
/// steps are never counted.
#[test]
fn the_command_runs_the_next_period_and_a_reset_before_the_reward_drops_it() {
    let mut st = stepper(Duration::from_millis(10));
    let mut sent = Vec::new();
    let t = Instant::now();
    st.reset(&reset_req(0, 0, 10, 0));
    st.start(t, sink(&mut sent)).unwrap();
    let t0 = sent[0].clock.clock;
    assert_eq!(st.status().physics_steps, 0);
    let c = || cmd(t0, &["LHipPitch"], &[0.1]);
    assert_eq!(st.on_command(c(), t, sink(&mut sent)).unwrap(), Progress::Waiting);
    assert_eq!(
        st.status().physics_steps,
        2,
        "the period after step 0, simulated on the command"
    );
    assert_eq!(st.on_command(c(), t, sink(&mut sent)).unwrap(), Progress::Waiting);
    assert_eq!(
        st.status().physics_steps,
        2,
        "a duplicate command simulates nothing more"
    );
    assert!(st.poll(t + Duration::from_millis(11), sink(&mut sent)).unwrap());
    assert_eq!(sent.len(), 2);
    assert_eq!(
        sent[1], sent[0],
        "the re-send is step 0's sample, not the one simulated ahead"
    );

    let (_, fresh) = st.reset(&reset_req(0, 1, 10, 0));
    assert!(fresh);
    assert_eq!(
        st.status().physics_steps,
        0,
        "the period simulated ahead of the retry is dropped"
    );
    st.start(t, sink(&mut sent)).unwrap();
    let t0 = sent.last().unwrap().clock.clock;
    st.on_reward(reward(t0, false), t, sink(&mut sent)).unwrap();
    assert!(matches!(
        st.on_command(cmd(t0, &[], &[]), t, sink(&mut sent)).unwrap(),
        Progress::Stepped(_)
    ));
    assert_eq!(st.status().physics_steps, 2);
}
