//! The indicator's side of the lockstep protocol (docs/protocol.md), without
//! DDS: join `imu` and `ground_truth` by stamp, answer each stamp once (a
//! re-sent sample gets the cached reward again), score only inside an
//! episode and from its first sample on, and summarise it when the
//! supervisor ends it, if every one of its steps was scored here: the
//! learner learns from the summary's rewards. An indicator restarted during
//! an episode (or after its END) answers nothing of it, so the supervisor
//! aborts and retries it.

use toddler_kit::lockstep::{Reply, Responder};
use toddler_kit::sync::ExactSync;
use toddler_msgs::ros::{Imu, Time};
use toddler_msgs::{EpisodeEvent, EpisodeSummary, GroundTruth, StepReward};

use crate::IndicatorConfig;
use crate::indicator::{Sample, StabilityIndicator};

/// One input of the join.
pub enum Part {
    Imu(Imu),
    Truth(GroundTruth),
}

const IMU: usize = 0;
const TRUTH: usize = 1;
/// Sets kept waiting for their other half; lockstep has at most one.
const MAX_PENDING: usize = 8;

pub struct IndicatorNode {
    indicator: StabilityIndicator,
    sync: ExactSync<Time, Part>,
    responder: Responder<Time, StepReward>,
    /// The stamp of the first sample of the episode being scored (the
    /// indicator holds its `(episode, attempt)`); `None` outside one.
    active: Option<Time>,
}

impl IndicatorNode {
    pub fn new(cfg: IndicatorConfig) -> Self {
        IndicatorNode {
            indicator: StabilityIndicator::new(cfg),
            sync: ExactSync::new(2, MAX_PENDING),
            responder: Responder::new(),
            active: None,
        }
    }

    /// A sample on `imu` or `ground_truth`: returns the reward to publish,
    /// if this completes a step (or repeats the last answered one).
    pub fn on_part(&mut self, part: Part) -> Option<StepReward> {
        let (slot, stamp) = match &part {
            Part::Imu(m) => (IMU, m.header.stamp),
            Part::Truth(m) => (TRUTH, m.header.stamp),
        };
        let start = self.active?;
        if stamp < start {
            return None;
        }
        // A re-sent sample of the step already answered: answer it again
        // (once per step, on its imu half), never recompute.
        if self.responder.last_key() == Some(stamp) {
            return match self.responder.handle(stamp, || unreachable!("cached key")) {
                Reply::Repeat(r) if slot == IMU => Some(r.clone()),
                _ => None,
            };
        }
        let (stamp, mut parts) = self.sync.push(slot, stamp, part)?;
        let (Some(Part::Truth(truth)), Some(Part::Imu(imu))) = (parts.pop(), parts.pop()) else {
            unreachable!("ExactSync returns the slots in order")
        };
        if self.indicator.fallen() || (self.indicator.steps() == 0 && stamp != start) {
            return None;
        }
        let sample = Sample {
            stamp,
            acc_x: imu.linear_acceleration.x,
            acc_y: imu.linear_acceleration.y,
            com_height: truth.com_height,
            distance: truth.distance,
            tilt: truth.tilt,
        };
        let indicator = &mut self.indicator;
        self.responder
            .handle(stamp, || indicator.on_sample(&sample))
            .answer()
            .cloned()
    }

    /// An episode event; returns the summary to publish at the episode's end.
    pub fn on_event(&mut self, ev: &EpisodeEvent) -> Option<EpisodeSummary> {
        let id = (ev.episode, ev.attempt);
        let ours = self.active.is_some() && self.indicator.episode() == id;
        match ev.phase {
            EpisodeEvent::PHASE_START => {
                if !ours {
                    self.begin(id, ev.header.stamp);
                }
                None
            }
            EpisodeEvent::PHASE_END if ours => {
                self.active = None;
                if self.indicator.steps() == 0 && ev.steps > 0 {
                    // None of its steps came here: an episode from before this
                    // indicator started, replayed from the topic's history.
                    tracing::debug!("END of episode {} from before this indicator's start", ev.episode);
                    return None;
                }
                if self.indicator.steps() != ev.steps {
                    tracing::warn!(
                        "END of episode {} with {} steps, of which this indicator scored {}: no summary",
                        ev.episode,
                        ev.steps,
                        self.indicator.steps()
                    );
                    return None;
                }
                Some(self.indicator.summary(ev.header.stamp))
            }
            EpisodeEvent::PHASE_ABORT if ours => {
                self.active = None;
                None
            }
            _ => None,
        }
    }

    fn begin(&mut self, (episode, attempt): (u32, u32), start: Time) {
        self.indicator.begin_episode(episode, attempt);
        self.sync.reset();
        self.responder.reset();
        self.active = Some(start);
    }
}
