//! Lockstep stepping (docs/protocol.md): publish the sample of step k; on the
//! learner's command for t_k apply it and advance one control period; on the
//! indicator's reward for t_k as well, publish the sample of step k + 1 (or
//! end the episode, dropping the period simulated ahead of a fall).
//! Re-sends on a wall-clock timeout; late or duplicated answers are ignored;
//! a repeated reset request gets the first answer again.

use std::time::{Duration, Instant};

use hdrhistogram::Histogram;
use toddler_kit::lockstep::{Requester, Verdict};
use toddler_msgs::ros::{Clock, Header, Imu, JointState, StringMsg, TFMessage, Time};
use toddler_msgs::{FootPressure, GroundTruth, ResetRequest, ResetResponse, SimStatus, StepReward};
use toddler_sim::{NaoSim, Rejection};

use crate::convert::{self, TfSplit};

/// Lockstep parties.
const LEARNER: usize = 0;
const INDICATOR: usize = 1;

/// Everything published for one control step, all with the step's stamp.
#[derive(Debug, Clone, PartialEq)]
pub struct StepMessages {
    pub clock: Clock,
    pub joint_states: JointState,
    pub imu: Imu,
    pub foot_pressure: FootPressure,
    pub ground_truth: GroundTruth,
    pub tf: TFMessage,
}

#[derive(Debug, Clone, Copy, PartialEq)]
struct Episode {
    episode: u32,
    max_steps: u32,
    step: u32,
    slope: f64,
    /// Stamp of the episode's first sample, ns.
    start_ns: u64,
}

/// The current step once its command is applied: the status after the
/// step, and the physics steps of the next period simulated already (0 if
/// the step ends the episode). Held until the step's reward comes.
#[derive(Debug, Clone, PartialEq)]
struct Applied {
    status: SimStatus,
    simulated: u64,
}

/// The wall time of the control steps so far, as the simulator lives them
/// (µs): a step runs from its start (the episode's first sample about to be
/// sent, or the previous step's answers complete) to its own answers
/// complete. It holds the physics, sending the sample, and the wait for both
/// answers: the round trips over DDS, the node logic alone in process. When
/// the command comes before the reward, the next period's physics falls in
/// the step whose answers it waits between; the sum over an episode is the
/// same either way.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct StepWall {
    pub steps: u64,
    pub p50_us: u64,
    pub p99_us: u64,
    pub max_us: u64,
}

impl std::fmt::Display for StepWall {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(
            f,
            "step wall time p50 {} us, p99 {} us, max {} us over {} steps",
            self.p50_us, self.p99_us, self.max_us, self.steps
        )
    }
}

/// What [`Stepper::on_command`] / [`Stepper::on_reward`] led to.
#[derive(Debug, Clone, PartialEq)]
pub enum Progress {
    /// Still waiting for an answer for the current step.
    Waiting,
    /// Both answers arrived; the next step's sample was sent. Every
    /// `status_every` completed steps this carries the status after the
    /// completed step (stamped with it), so no two statuses share a stamp.
    Stepped(Option<SimStatus>),
    /// The episode is over (time limit or fall); the final status.
    Ended(SimStatus),
}

pub struct Stepper {
    sim: NaoSim,
    tf: TfSplit,
    urdf: String,
    requester: Requester<Time, StepMessages>,
    episode: Option<Episode>,
    /// The episode that ended last (its stamps label the final status).
    finished: Option<Episode>,
    last_reset: Option<((u32, u32), ResetResponse)>,
    command: Option<JointState>,
    reward: Option<StepReward>,
    /// The current step, its command applied, while its reward is awaited.
    applied: Option<Applied>,
    /// Physics steps simulated ahead of a fall or of a retry's reset, not
    /// counted in `sim_status`.
    discarded_physics_steps: u64,
    rejected_stale: u64,
    settle_periods: u32,
    status_every: u32,
    logged: [bool; Rejection::KINDS],
    /// When the current step started (see [`StepWall`]).
    step_from: Option<Instant>,
    step_wall: Histogram<u64>,
}

impl Stepper {
    /// `settle_secs` of StandInit are simulated after every reset, before the
    /// episode's first sample; a status is reported every `status_every` steps.
    pub fn new(
        sim: NaoSim,
        urdf: &str,
        resend_timeout: Duration,
        settle_secs: f64,
        status_every: u32,
    ) -> Result<Self, String> {
        let settle_periods = (settle_secs / sim.config().control_period).round() as u32;
        Ok(Stepper {
            tf: TfSplit::from_urdf(urdf)?,
            urdf: urdf.to_string(),
            sim,
            requester: Requester::new(2, resend_timeout),
            episode: None,
            finished: None,
            last_reset: None,
            command: None,
            reward: None,
            applied: None,
            discarded_physics_steps: 0,
            rejected_stale: 0,
            settle_periods,
            status_every: status_every.max(1),
            logged: [false; Rejection::KINDS],
            step_from: None,
            // 1 µs to an hour, 3 significant digits.
            step_wall: Histogram::new_with_bounds(1, 3_600_000_000, 3).map_err(|e| e.to_string())?,
        })
    }

    pub fn robot_description(&self) -> StringMsg {
        StringMsg {
            data: self.urdf.clone(),
        }
    }

    /// The URDF's fixed joints and world → ground at the slope of the last
    /// reset (stamp 0: static transforms hold at every time, as in tf2).
    pub fn tf_static(&self) -> TFMessage {
        self.tf
            .fixed(&self.sim.transforms(), &self.sim.ground_transform(), Time::default())
    }

    pub fn running(&self) -> bool {
        self.episode.is_some()
    }

    /// Handles a reset request. A repeat of the last (episode, attempt) is a
    /// re-sent request: it gets the same answer and resets nothing. The
    /// first sample of the new episode is sent by the next
    /// [`start`](Self::start) (after the caller has answered the request).
    pub fn reset(&mut self, req: &ResetRequest) -> (ResetResponse, bool) {
        let id = (req.episode, req.attempt);
        if let Some((_, resp)) = self.last_reset.as_ref().filter(|(last, _)| *last == id) {
            return (resp.clone(), false);
        }
        let problems: Vec<String> = [
            (!(req.slope.is_finite() && req.slope.abs() <= 0.5))
                .then(|| format!("slope {} (must be within ±0.5 rad)", req.slope)),
            (!(req.friction.is_finite() && req.friction >= 0.0))
                .then(|| format!("friction {} (must be >= 0)", req.friction)),
            (req.max_steps == 0).then(|| "max_steps 0 (must be > 0)".to_string()),
        ]
        .into_iter()
        .flatten()
        .collect();
        if !problems.is_empty() {
            let resp = ResetResponse {
                success: false,
                message: format!("invalid reset: {}", problems.join(", ")),
                ..Default::default()
            };
            return (resp, false);
        }
        if let Some(ep) = self.episode {
            // The supervisor resets during an episode only to retry it after
            // a stall; a reset from anyone else (`ros2 service call`) ends the
            // run's episode and takes its clock back.
            tracing::warn!(
                "reset for episode {} attempt {} while episode {} was at step {} of {}: that episode ends here \
                 (a retry after a stall, or another client of the reset service)",
                req.episode,
                req.attempt,
                ep.episode,
                ep.step,
                ep.max_steps
            );
        }
        // A period simulated ahead of a reward that never came (a retry
        // after a stall) is dropped as one ahead of a fall is.
        if let Some(a) = self.applied.take() {
            self.discarded_physics_steps += a.simulated;
        }
        self.sim.reset(req.slope, req.friction);
        if self.settle_periods > 0 {
            for _ in 0..self.settle_periods {
                self.sim.step_control();
            }
            self.sim.restart_clock();
        }
        self.requester.reset();
        self.command = None;
        self.reward = None;
        self.episode = Some(Episode {
            episode: req.episode,
            max_steps: req.max_steps,
            step: 0,
            slope: req.slope,
            start_ns: req.start.as_nanos(),
        });
        let resp = ResetResponse {
            success: true,
            message: format!(
                "episode {} attempt {} on slope {} rad",
                req.episode, req.attempt, req.slope
            ),
            stamp: req.start,
            com_height: self.sim.sensors().truth.com_height,
        };
        self.last_reset = Some((id, resp.clone()));
        (resp, true)
    }

    /// Sends the first sample of the episode set up by [`reset`](Self::reset).
    pub fn start<E>(&mut self, now: Instant, send: impl FnMut(&StepMessages) -> Result<(), E>) -> Result<(), E> {
        let msgs = self.messages();
        self.step_from = Some(now);
        self.requester.send(msgs.clock.clock, msgs, now, send)
    }

    /// The episode's start plus the simulator's time since its reset: the
    /// run's timeline continues across episodes.
    fn stamp(&self) -> Time {
        let start = self.episode.or(self.finished).map_or(0, |e| e.start_ns);
        Time::from_nanos(start + (self.sim.time() * 1e9).round() as u64)
    }

    fn messages(&self) -> StepMessages {
        let (s, stamp) = (self.sim.sensors(), self.stamp());
        let slope = self.episode.map_or(0.0, |e| e.slope);
        StepMessages {
            clock: Clock { clock: stamp },
            joint_states: convert::joint_states(self.sim.joint_names(), s, stamp),
            imu: convert::imu(s, stamp),
            foot_pressure: convert::foot_pressure(s, stamp),
            ground_truth: convert::ground_truth(s, slope, stamp),
            tf: self.tf.dynamic(&self.sim.transforms(), stamp),
        }
    }

    /// A `joint_commands` sample (the learner's answer).
    pub fn on_command<E>(
        &mut self,
        cmd: JointState,
        now: Instant,
        send: impl FnMut(&StepMessages) -> Result<(), E>,
    ) -> Result<Progress, E> {
        if self.accept(LEARNER, cmd.header.stamp) {
            self.command = Some(cmd);
        }
        self.advance(now, send)
    }

    /// A `reward` sample (the indicator's answer).
    pub fn on_reward<E>(
        &mut self,
        r: StepReward,
        now: Instant,
        send: impl FnMut(&StepMessages) -> Result<(), E>,
    ) -> Result<Progress, E> {
        if self.accept(INDICATOR, r.header.stamp) {
            self.reward = Some(r);
        }
        self.advance(now, send)
    }

    fn accept(&mut self, party: usize, stamp: Time) -> bool {
        if self.episode.is_none() {
            return false;
        }
        match self.requester.on_answer(party, stamp) {
            Verdict::Completed | Verdict::Partial => true,
            Verdict::Stale | Verdict::Unexpected => {
                self.rejected_stale += 1;
                false
            }
            Verdict::Duplicate => false,
        }
    }

    /// The command is applied, and the next period simulated, as soon as
    /// the command is in: the indicator's reward decides only whether that
    /// period's sample is sent (no fall) or dropped with the episode's end,
    /// so the physics need not wait for it.
    fn advance<E>(&mut self, now: Instant, send: impl FnMut(&StepMessages) -> Result<(), E>) -> Result<Progress, E> {
        let Some(ep) = self.episode else {
            return Ok(Progress::Waiting);
        };
        let last = ep.step + 1 >= ep.max_steps;
        if self.applied.is_none() {
            let Some(cmd) = self.command.take() else {
                return Ok(Progress::Waiting);
            };
            if let Err(why) = self.sim.command(&cmd.name, &cmd.position) {
                self.log_rejection(&why);
            }
            let status = self.status();
            let before = self.sim.physics_steps();
            if !(last || self.reward.as_ref().is_some_and(|r| r.fell)) {
                self.sim.step_control();
            }
            let simulated = self.sim.physics_steps() - before;
            self.applied = Some(Applied { status, simulated });
        }
        let Some(reward) = self.reward.take() else {
            return Ok(Progress::Waiting);
        };
        let Applied { status, simulated } = self.applied.take().expect("checked");
        if let Some(from) = self.step_from.take() {
            let us = now.saturating_duration_since(from).as_micros();
            self.step_wall.saturating_record(u64::try_from(us).unwrap_or(u64::MAX));
        }
        if reward.fell || last {
            self.discarded_physics_steps += simulated;
            self.episode = None;
            self.finished = Some(ep);
            return Ok(Progress::Ended(status));
        }
        self.episode = Some(Episode {
            step: ep.step + 1,
            ..ep
        });
        let msgs = self.messages();
        self.step_from = Some(now);
        self.requester.send(msgs.clock.clock, msgs, now, send)?;
        Ok(Progress::Stepped((ep.step % self.status_every == 0).then_some(status)))
    }

    /// Re-sends the current sample if an answer is overdue.
    pub fn poll<E>(&mut self, now: Instant, send: impl FnMut(&StepMessages) -> Result<(), E>) -> Result<bool, E> {
        self.requester.poll(now, send)
    }

    pub fn deadline(&self) -> Option<Instant> {
        self.requester.deadline()
    }

    /// Steps of the current episode so far.
    pub fn step(&self) -> Option<u32> {
        self.episode.map(|e| e.step)
    }

    fn log_rejection(&mut self, why: &Rejection) {
        let kind = why.kind();
        if !self.logged[kind] {
            self.logged[kind] = true;
            tracing::warn!(
                "joint command rejected (previous targets hold; counted in sim_status, logged once per kind): {why}"
            );
        }
    }

    /// Answers that came for an older step (late copies after a re-send).
    /// Not in `sim_status`: it depends on wall-clock timing, and bags of two
    /// runs with the same seed must be identical.
    pub fn stale_answers(&self) -> u64 {
        self.rejected_stale
    }

    /// The wall time of every control step completed so far.
    pub fn step_wall(&self) -> StepWall {
        let h = &self.step_wall;
        StepWall {
            steps: h.len(),
            p50_us: h.value_at_quantile(0.5),
            p99_us: h.value_at_quantile(0.99),
            max_us: h.max(),
        }
    }

    /// Re-sends so far.
    pub fn resends(&self) -> u64 {
        self.requester.stats().resends
    }

    /// The command filter's counters (`sim_status`), stamped now.
    pub fn status(&self) -> SimStatus {
        let c = self.sim.counters();
        SimStatus {
            header: Header::new(self.stamp(), ""),
            physics_steps: self.sim.physics_steps() - self.discarded_physics_steps,
            commands_applied: c.accepted,
            rejected_non_finite: c.rejected_non_finite,
            rejected_unknown_joint: c.rejected_unknown_joint,
            rejected_length_mismatch: c.rejected_length_mismatch,
            rejected_duplicate_joint: c.rejected_duplicate_joint,
            rejected_out_of_range: c.rejected_out_of_range,
        }
    }
}
