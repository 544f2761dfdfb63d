//! The `learner` node: the layered CPG + eNAC of `toddler_learner` on the ROS 2
//! graph (docs/protocol.md).
//!
//! ```text
//! learner [--ros-args -p seed:=1 -p run_dir:=bags/seed1 -p preset:=stepping ...]
//! ```
//! Parameters: see `params.rs` (each declaration carries its description).
//! Topics: subscribes `joint_states`, `imu`, `foot_pressure` (sensor),
//! `episode`, `episode_summary` (event); publishes `joint_commands` (command),
//! `cpg_state` (sensor), `policy` (event, transient local). All the protocol
//! logic lives in `node.rs`; this file only moves messages.
//!
//! Exit: 0 on SIGINT/SIGTERM; 2 on a bad parameter; 1 on a corrupt or
//! mismatched checkpoint (one line naming the file) or a failed checkpoint write.

use std::process::ExitCode;

use ros2_client::{Publisher, ROSTime, Subscription, SystemTime};
use serde::de::DeserializeOwned;
use toddler_kit::shutdown::Shutdown;
use toddler_kit::waiter::{MAX_WAIT, Waiter, take, take_with_info};
use toddler_kit::{Kit, KitError, qos, run};
use toddler_msgs::ros::{Imu, JointState};
use toddler_msgs::{CpgState, EpisodeEvent, EpisodeSummary, FootPressure, PolicyUpdate};

use toddler_learner::node::{Answer, LearnerNode, Sensor, Written};
use toddler_learner::params;

fn main() -> ExitCode {
    // Before the participant exists: an `episode` event written earlier can
    // only come from the topic's history.
    let started = ROSTime::from(SystemTime::now());
    run(|| {
        let setup = Kit::setup_from_env("learner", params::decls())?;
        let cfg = params::node_config(setup.params())?;
        if setup.check_only() {
            return Ok(());
        }
        let mut kit = setup.start(Shutdown::install()?)?;
        tracing::info!("run directory {}, seed {}", cfg.run_dir.display(), cfg.seed);
        let (mut node, republish) = LearnerNode::start(cfg).map_err(KitError::Other)?;
        if let Some(d) = node.last_decided() {
            tracing::info!(
                "resumed after episode {d} ({} updates so far)",
                republish.as_ref().map_or(0, |p| p.updates)
            );
        }

        let commands: Publisher<JointState> = kit.publisher("joint_commands", qos::command())?;
        let cpg: Publisher<CpgState> = kit.publisher("cpg_state", qos::sensor())?;
        let policy: Publisher<PolicyUpdate> = kit.publisher("policy", qos::event())?;
        let mut joints: Subscription<JointState> = kit.subscription("joint_states", qos::lockstep_input())?;
        let mut imu: Subscription<Imu> = kit.subscription("imu", qos::lockstep_input())?;
        let mut feet: Subscription<FootPressure> = kit.subscription("foot_pressure", qos::lockstep_input())?;
        let mut summaries: Subscription<EpisodeSummary> = kit.subscription("episode_summary", qos::event())?;
        let mut events: Subscription<EpisodeEvent> = kit.subscription("episode", qos::event())?;
        let mut waiter = Waiter::new()?;
        waiter.register(&mut events)?;
        waiter.register(&mut summaries)?;
        waiter.register(&mut joints)?;
        waiter.register(&mut imu)?;
        waiter.register(&mut feet)?;

        // A supervisor waiting for this decision when the learner died gets it now
        // (transient local: also one that subscribes later).
        if let Some(p) = republish {
            publish(&policy, p, "policy")?;
        }

        let answer = |a: Option<Answer>| -> Result<(), KitError> {
            // The command and the CPG state of one step leave together.
            toddler_kit::coalesce_writes(|| match a {
                Some((cmd, state)) => {
                    publish(&commands, cmd, "joint_commands")?;
                    publish(&cpg, state, "cpg_state")
                }
                None => Ok(()),
            })
        };
        let shutdown = kit.shutdown().clone();
        while !shutdown.requested() {
            kit.serve_parameters()?;
            waiter.wait(MAX_WAIT)?;
            // Events first, so that a START and the episode's first sample that
            // arrive together are handled in that order.
            while let Some((ev, info)) = take_with_info(&events, "episode")? {
                let written = match info.source_timestamp() {
                    Some(t) if t < started => Written::BeforeStart,
                    _ => Written::Live,
                };
                if let Some(p) = node.on_event_written(&ev, written).map_err(KitError::Other)? {
                    publish(&policy, p, "policy")?;
                }
            }
            for s in drain(&summaries, "episode_summary")? {
                if let Some(p) = node.on_summary(&s).map_err(KitError::Other)? {
                    publish(&policy, p, "policy")?;
                }
            }
            for m in drain(&joints, "joint_states")? {
                answer(node.on_sensor(Sensor::Joints(m)))?;
            }
            for m in drain(&imu, "imu")? {
                answer(node.on_sensor(Sensor::Imu(m)))?;
            }
            for m in drain(&feet, "foot_pressure")? {
                answer(node.on_sensor(Sensor::Feet(m)))?;
            }
            // An END whose last sample was answered only now.
            if let Some(p) = node.poll_decision().map_err(KitError::Other)? {
                publish(&policy, p, "policy")?;
            }
        }
        let s = node.stats();
        tracing::info!(
            "stopping: answered {} samples ({} repeated from cache, {} refused, {} stale, {} outside an episode), \
             {} targets saturated to joint limits, {} rewards learned from ({} summaries ignored), {} replayed events",
            s.answered,
            s.repeated,
            s.refused,
            s.stale,
            s.outside_episode,
            s.saturated,
            s.rewards,
            s.summaries_ignored,
            s.replayed_events
        );
        Ok(())
    })
}

/// Everything a subscription holds now (readers notify edge-triggered).
fn drain<M: DeserializeOwned + 'static>(sub: &Subscription<M>, topic: &str) -> Result<Vec<M>, KitError> {
    let mut out = Vec::new();
    while let Some(m) = take(sub, topic)? {
        out.push(m);
    }
    Ok(out)
}

fn publish<M: serde::Serialize>(p: &Publisher<M>, m: M, topic: &str) -> Result<(), KitError> {
    p.publish(m).map_err(|e| KitError::Dds(format!("publish {topic}: {e}")))
}
