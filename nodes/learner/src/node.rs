//! The `learner` node's logic, without DDS: messages in, messages out. `main.rs`
//! only moves samples between DDS and a [`LearnerNode`]; the tests below drive it
//! directly.
//!
//! Rules (docs/protocol.md):
//! - A sensor sample is `joint_states` + `imu` + `foot_pressure` of one stamp
//!   (joined with the kit's `ExactSync`). Each stamp is answered once
//!   (`joint_commands` + `cpg_state`); a full duplicate of the last answered
//!   stamp (a re-send of the simulator) is answered again from the kit's
//!   `Responder` cache, never recomputed; older stamps get nothing.
//! - Samples are answered only inside an episode, i.e. after its `PHASE_START`,
//!   and in sequence: the n-th fresh sample of an episode must carry the stamp
//!   start + n · control_period (± half a period), start being the stamp of
//!   the episode's START event. A sample that does not (the learner
//!   joined an episode already under way, e.g. after a crash, or a late copy from
//!   the previous episode) is not answered, so the supervisor sees no progress,
//!   aborts the episode and retries it from step 0. An attempt whose START
//!   was written before this learner started and whose first sample here is
//!   a later step is not answered at all from then on ([`Written`]): its
//!   retry keeps its stamps, so a retry's sample that overtook the ABORT
//!   would otherwise be taken for this attempt's.
//! - Rewards come once per episode, in the stability indicator's
//!   `EpisodeSummary` (one r per step, in step order), not per step: eNAC
//!   needs them only at the end, and a per-step `reward` sample would cost the
//!   lockstep's CPU a datagram and two wake-ups every control step. A summary
//!   of another episode or another attempt of it, a repeat, one whose rewards
//!   do not match its `steps` or are not finite, or one whose `steps` is not
//!   its END's is ignored (counted, never learned from); one taken before an
//!   END that disagrees with it is dropped at the END, so a right one can
//!   still come. Events and summaries name the attempt (the supervisor counts
//!   the runs of an episode, the indicator copies START's), so a learner
//!   restarted after an episode's END never takes that attempt's summary,
//!   still in the transient-local history, for the retry's.
//! - `PHASE_END` with `steps`: once the summary with the rewards of all `steps`
//!   steps is in, the learner's eNAC update runs, the checkpoint is written (atomically, with the
//!   decision inside it) and the `PolicyUpdate` is returned for publishing. Its
//!   stamp is that of the episode's last sample; `gar` is NaN until the first
//!   evaluation has completed.
//! - `PHASE_ABORT` drops the open episode (nothing of it is learned).
//! - Idempotence over restarts and replays (transient-local `episode`): events
//!   of episodes up to the last decided one never reach the learner again. A
//!   START or END of the last decided episode returns its decision again (so a
//!   supervisor that missed it gets it) and a START of it opens an answer-only
//!   stream, nothing learned, so that a re-run of that episode can step. Its
//!   answers are the episode's own (θ at its start, kept in the checkpoint,
//!   and its noise stream), so a run stopped after the learner's decision but
//!   before the supervisor's row re-runs the episode as it ran. Events of
//!   older episodes are ignored.

use std::path::{Path, PathBuf};

use serde::{Deserialize, Serialize};
use toddler_kit::lockstep::Responder;
use toddler_kit::sync::ExactSync;
use toddler_msgs::cdr::{from_cdr, to_cdr};
use toddler_msgs::ros::{Header, Imu, JointState, Time};
use toddler_msgs::{CpgState, EpisodeEvent, EpisodeSummary, FootPressure, PolicyUpdate};

use crate::actor::Theta;
use crate::checkpoint::{self, hex, unhex};
use crate::limits::JointLimits;
use crate::{Command, CpgSnapshot, Learner, PolicyDecision};

use crate::params::NodeConfig;
use crate::sensors::sensor_input;

/// One message of the three sensor topics, for the exact-time join.
#[derive(Clone, Debug)]
pub enum Sensor {
    Joints(JointState),
    Imu(Imu),
    Feet(FootPressure),
}

impl Sensor {
    fn slot_and_key(&self) -> (usize, u64) {
        match self {
            Sensor::Joints(m) => (0, m.header.stamp.as_nanos()),
            Sensor::Imu(m) => (1, m.header.stamp.as_nanos()),
            Sensor::Feet(m) => (2, m.header.stamp.as_nanos()),
        }
    }
}

/// The answer to one sample: `joint_commands` and `cpg_state`.
pub type Answer = (JointState, CpgState);

/// When an `episode` event was written, against this learner's start.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Written {
    /// While this learner ran (also when the writer sent no source timestamp).
    Live,
    /// Before this learner started: it comes from the topic's
    /// transient-local history.
    BeforeStart,
}

/// Counters, for logs and tests.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct NodeStats {
    pub answered: u64,
    pub repeated: u64,
    /// Samples outside any episode (before its START, after its ABORT).
    pub outside_episode: u64,
    /// Stamps older than the last answered one.
    pub stale: u64,
    /// Samples not answered because they are not the episode's next step, come
    /// after its last step, or lack a joint.
    pub refused: u64,
    /// Rewards learned from.
    pub rewards: u64,
    /// Command targets saturated to their joint's limits.
    pub saturated: u64,
    pub summaries_ignored: u64,
    /// Events of episodes already decided.
    pub replayed_events: u64,
}

/// What the node saves in the learner's checkpoint beside the learner's state
/// (same file, same atomic write): the last decision as published, and θ at
/// that episode's start, so that a re-run of it is answered as it was.
#[derive(Serialize, Deserialize)]
struct Annex {
    last_decided: u32,
    /// The `PolicyUpdate` as CDR (hex): every float bit for bit, NaN included.
    policy_cdr: String,
    /// Absent in checkpoints of earlier versions (a re-run then gets the
    /// mean policy).
    #[serde(default)]
    theta_start: Option<Theta>,
}

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Mode {
    /// The learner's episode: explores, records, learns.
    Learning,
    /// A re-run of an already decided episode: answered as the episode was
    /// (its θ at start, its noise stream), nothing recorded.
    Replay,
}

/// The answering side of one episode.
struct Stream {
    episode: u32,
    mode: Mode,
    /// Stamp of the episode's first sample (its START's stamp), ns.
    start_ns: u64,
    /// Fresh samples answered so far.
    answered: u32,
    last_key: Option<u64>,
    /// Duplicate slots seen for `last_key` (a full set is answered again).
    dup: [bool; 3],
    /// After the decision: no fresh sample beyond the episode's `steps`.
    limit: Option<u32>,
    warned: bool,
    /// The last stamp refused as not the next step (counted once).
    refused_key: Option<u64>,
    /// Its START was written before this learner started (it came from the
    /// topic's transient-local history).
    before_start: bool,
    /// Such a stream whose first sample was a later step than its first:
    /// the attempt went on without this learner, which answers none of it.
    abandoned: bool,
}

impl Stream {
    fn new(episode: u32, mode: Mode, start_ns: u64, written: Written) -> Self {
        Stream {
            episode,
            mode,
            start_ns,
            answered: 0,
            last_key: None,
            dup: [false; 3],
            limit: None,
            warned: false,
            refused_key: None,
            before_start: written == Written::BeforeStart,
            abandoned: false,
        }
    }

    /// Says once per stream why a sample goes unanswered.
    fn warn_refused(&mut self, key: u64, why: &str) {
        if !self.warned {
            tracing::warn!(
                "episode {}: sample at t = {:.3} s not answered: {why}",
                self.episode,
                key as f64 * 1e-9
            );
            self.warned = true;
        }
    }

    /// Whether `key` is this stream's next step; if not, it is refused
    /// (counted once per stamp in `refused`, said once per stream).
    ///
    /// A stream whose START came from the history and whose first sample is
    /// a later step is abandoned: every sample after it is refused too. Its
    /// retry's samples carry the same stamps, and one that came before the
    /// ABORT (a repaired event datagram is late) would otherwise be
    /// answered here, leaving the retry waiting for a step already answered.
    /// A stream opened live keeps answering its next step: a late sample of
    /// the aborted attempt before it (stamped later) is only refused.
    fn is_next_step(&mut self, key: u64, period: u64, stats: &mut NodeStats) -> bool {
        let expected = self.start_ns + self.answered as u64 * period;
        if !self.abandoned && key.abs_diff(expected) <= period / 2 {
            return true;
        }
        if self.refused_key != Some(key) {
            self.refused_key = Some(key);
            stats.refused += 1;
        }
        if self.before_start && self.answered == 0 && key > expected {
            self.abandoned = true;
        }
        let next = format!("t = {:.3} s", expected as f64 * 1e-9);
        let why = if self.abandoned {
            format!(
                "the attempt began before this learner started and went on without it (its next step is {next}): \
                 none of its samples is answered"
            )
        } else {
            format!("it is not the episode's next step ({next}); the episode began without this learner")
        };
        self.warn_refused(key, &format!("{why}; the supervisor will abort and retry it"));
        false
    }
}

/// The learner's open episode: its END and its rewards.
struct Open {
    episode: u32,
    /// θ when it started.
    theta_start: Theta,
    /// Which run of the episode (a retry after an abort is the next).
    attempt: u32,
    /// `(steps, stamp)` of its PHASE_END.
    end: Option<(u32, Time)>,
    /// r of each step, from the indicator's summary.
    rewards: Option<Vec<f64>>,
}

struct Decided {
    episode: u32,
    policy: PolicyUpdate,
    theta_start: Option<Theta>,
}

pub struct LearnerNode {
    learner: Learner,
    /// Answers a re-run of the last decided episode (`Mode::Replay`).
    replay: Option<Learner>,
    limits: JointLimits,
    run_dir: PathBuf,
    period_ns: u64,
    sync: ExactSync<u64, Sensor>,
    responder: Responder<u64, Answer>,
    stream: Option<Stream>,
    open: Option<Open>,
    decided: Option<Decided>,
    stats: NodeStats,
}

impl LearnerNode {
    /// Resumes from `run_dir`'s checkpoint when there is one (any problem with it
    /// is an error naming the file: the node never starts over silently), else
    /// starts fresh. Also returns the last decision, to be published again.
    pub fn start(cfg: NodeConfig) -> Result<(Self, Option<PolicyUpdate>), String> {
        let path = checkpoint::path(&cfg.run_dir);
        let period_ns = (cfg.learner.cpg.control_period * 1e9).round() as u64;
        let learner = match Learner::resume(&cfg.run_dir, &cfg.learner).map_err(|e| e.to_string())? {
            Some(l) if l.seed() != cfg.seed => {
                return Err(format!(
                    "checkpoint {} was written with seed {}, given seed {}; use a new run directory or the same seed",
                    path.display(),
                    l.seed(),
                    cfg.seed
                ));
            }
            Some(l) => l,
            None => Learner::new(cfg.learner, cfg.seed).map_err(|e| e.to_string())?,
        };
        let decided = match learner.annex() {
            None => None,
            Some(v) => {
                let bad = |what: &str| format!("corrupt checkpoint {}: node record: {what}", path.display());
                let a: Annex = serde_json::from_value(v.clone()).map_err(|e| bad(&e.to_string()))?;
                let bytes = unhex(&a.policy_cdr).ok_or_else(|| bad("policy_cdr is not hex"))?;
                let policy: PolicyUpdate = from_cdr(&bytes).map_err(|e| bad(&format!("policy_cdr: {e}")))?;
                if policy.episode != a.last_decided {
                    return Err(bad("policy of another episode"));
                }
                Some(Decided {
                    episode: a.last_decided,
                    policy,
                    theta_start: a.theta_start,
                })
            }
        };
        check_summary_agrees(&cfg.run_dir, decided.as_ref().map(|d| d.episode))?;
        let republish = decided.as_ref().map(|d| d.policy.clone());
        let node = LearnerNode {
            learner,
            replay: None,
            limits: cfg.limits,
            run_dir: cfg.run_dir,
            period_ns,
            sync: ExactSync::new(3, 8),
            responder: Responder::new(),
            stream: None,
            open: None,
            decided,
            stats: NodeStats::default(),
        };
        Ok((node, republish))
    }

    pub fn stats(&self) -> NodeStats {
        self.stats
    }

    #[cfg(test)]
    pub fn learner(&self) -> &Learner {
        &self.learner
    }

    /// The last decided episode (from this run or the checkpoint).
    pub fn last_decided(&self) -> Option<u32> {
        self.decided.as_ref().map(|d| d.episode)
    }

    /// One message of `joint_states`, `imu` or `foot_pressure`. Returns the answer
    /// to publish when it completes a sample (or a full re-send of the last one).
    pub fn on_sensor(&mut self, msg: Sensor) -> Option<Answer> {
        let (slot, key) = msg.slot_and_key();
        let Some(st) = self.stream.as_mut() else {
            self.stats.outside_episode += 1;
            return None;
        };
        if let Some(last) = st.last_key {
            if key == last {
                st.dup[slot] = true;
                if st.dup.iter().all(|d| *d) {
                    st.dup = [false; 3];
                    return self.repeat(key);
                }
                return None;
            }
            if key < last {
                self.stats.stale += 1;
                return None;
            }
        }
        // Only the next step enters the synchronizer: a set completed there by
        // a late sample of an aborted attempt (stamped later: a retry keeps the
        // episode's stamps) would make every real step after it look stale.
        if !st.is_next_step(key, self.period_ns, &mut self.stats) {
            return None;
        }
        let (key, set) = self.sync.push(slot, key, msg)?;
        let mut it = set.into_iter();
        match (it.next(), it.next(), it.next()) {
            (Some(Sensor::Joints(js)), Some(Sensor::Imu(imu)), Some(Sensor::Feet(feet))) => {
                self.on_sample(key, &js, &imu, &feet)
            }
            _ => unreachable!("ExactSync returns the slots in order"),
        }
    }

    fn repeat(&mut self, key: u64) -> Option<Answer> {
        self.stats.repeated += 1;
        self.responder
            .handle(key, || unreachable!("only the cached key is repeated"))
            .answer()
            .cloned()
    }

    /// One joined sample of stamp `key` (ns).
    pub fn on_sample(&mut self, key: u64, js: &JointState, imu: &Imu, feet: &FootPressure) -> Option<Answer> {
        let period = self.period_ns;
        let Some(st) = self.stream.as_mut() else {
            self.stats.outside_episode += 1;
            return None;
        };
        match st.last_key.map(|last| key.cmp(&last)) {
            Some(std::cmp::Ordering::Equal) => return self.repeat(key),
            Some(std::cmp::Ordering::Less) => {
                self.stats.stale += 1;
                return None;
            }
            _ => {}
        }
        if st.limit.is_some_and(|limit| st.answered >= limit) {
            self.stats.refused += 1;
            return None;
        }
        if !st.is_next_step(key, period, &mut self.stats) {
            return None;
        }
        let input = match sensor_input(js, imu, feet) {
            Ok(i) => i,
            Err(e) => {
                self.stats.refused += 1;
                st.warn_refused(key, &e);
                return None;
            }
        };
        let answering = match (st.mode, self.replay.as_mut()) {
            (Mode::Replay, Some(replay)) => replay,
            _ => &mut self.learner,
        };
        let (mut cmd, mut snap) = answering.on_sensors(&input);
        self.stats.saturated += self.limits.saturate(&mut cmd.positions) as u64;
        if st.mode == Mode::Replay || self.open.is_none() {
            // Outside the learner's episode the library reports episode 0, step 0.
            snap.episode = st.episode;
            snap.step = st.answered;
        }
        let stamp = Time::from_nanos(key);
        let answer = (command_msg(&cmd, stamp), cpg_msg(&snap, stamp));
        st.answered += 1;
        st.last_key = Some(key);
        st.dup = [false; 3];
        self.stats.answered += 1;
        self.responder.handle(key, || answer).answer().cloned()
    }

    /// The indicator's `episode_summary`. Returns the decision when it
    /// completes an ended episode.
    pub fn on_summary(&mut self, summary: &EpisodeSummary) -> Result<Option<PolicyUpdate>, String> {
        let Some(open) = self
            .open
            .as_mut()
            .filter(|o| (o.episode, o.attempt) == (summary.episode, summary.attempt) && o.rewards.is_none())
        else {
            self.stats.summaries_ignored += 1;
            return Ok(None);
        };
        let rewards = &summary.rewards;
        let end_steps = open.end.map(|(steps, _)| steps);
        if rewards.len() != summary.steps as usize
            || !rewards.iter().all(|r| r.is_finite())
            || end_steps.is_some_and(|steps| steps != summary.steps)
        {
            tracing::error!(
                "episode {}: summary of {} steps with {} rewards, {} of them not finite, END's steps {:?}; \
                 not learned from",
                open.episode,
                summary.steps,
                rewards.len(),
                rewards.iter().filter(|r| !r.is_finite()).count(),
                end_steps
            );
            self.stats.summaries_ignored += 1;
            return Ok(None);
        }
        open.rewards = Some(rewards.clone());
        self.try_finish()
    }

    /// One `episode` event written while this learner runs. Returns a
    /// decision to publish (new or repeated).
    pub fn on_event(&mut self, ev: &EpisodeEvent) -> Result<Option<PolicyUpdate>, String> {
        self.on_event_written(ev, Written::Live)
    }

    /// One `episode` event, written as `written` says.
    pub fn on_event_written(&mut self, ev: &EpisodeEvent, written: Written) -> Result<Option<PolicyUpdate>, String> {
        let e = ev.episode;
        if let Some(d) = self.decided.as_ref().filter(|d| e <= d.episode) {
            self.stats.replayed_events += 1;
            if e < d.episode {
                tracing::debug!(
                    "ignoring phase {} of episode {e}: episode {} is already decided",
                    ev.phase,
                    d.episode
                );
                return Ok(None);
            }
            let policy = d.policy.clone();
            match ev.phase {
                EpisodeEvent::PHASE_START => {
                    if self
                        .stream
                        .as_ref()
                        .is_none_or(|s| s.episode != e || s.mode != Mode::Replay)
                    {
                        tracing::info!(
                            "episode {e} is already decided (its update is applied once): repeating the decision; \
                             a re-run of it is answered as the episode was and is not learned from"
                        );
                        let replay = d.theta_start.map(|theta| {
                            let mut r = self.learner.replica_at(theta);
                            r.begin_episode(e);
                            r
                        });
                        self.open_stream(e, Mode::Replay, ev.header.stamp.as_nanos(), written);
                        self.replay = replay;
                    }
                }
                EpisodeEvent::PHASE_END | EpisodeEvent::PHASE_ABORT => {
                    if self.stream.as_ref().is_some_and(|s| s.mode == Mode::Replay) {
                        self.close_stream();
                    }
                    if ev.phase == EpisodeEvent::PHASE_ABORT {
                        return Ok(None);
                    }
                }
                _ => return Ok(None),
            }
            return Ok(Some(policy));
        }
        match ev.phase {
            EpisodeEvent::PHASE_START => {
                if let Some(open) = &self.open {
                    let untouched = open.rewards.is_none() && self.stream.as_ref().is_some_and(|s| s.answered == 0);
                    if (open.episode, open.attempt) == (e, ev.attempt) && untouched {
                        return Ok(None); // the same START twice
                    }
                    tracing::warn!(
                        "START of episode {e} attempt {} while attempt {} of episode {} is open: dropping that one \
                         (nothing of it is learned)",
                        ev.attempt,
                        open.attempt,
                        open.episode
                    );
                }
                if self.learner.set_slope(ev.slope) {
                    tracing::info!(
                        "episode {e}: slope {} rad is a new task (convergence and GAR start again)",
                        ev.slope
                    );
                }
                self.learner.begin_episode(e);
                self.learner.plan_episode_length(ev.max_steps);
                self.open = Some(Open {
                    episode: e,
                    theta_start: *self.learner.theta(),
                    attempt: ev.attempt,
                    end: None,
                    rewards: None,
                });
                self.open_stream(e, Mode::Learning, ev.header.stamp.as_nanos(), written);
                tracing::debug!("episode {e} started");
                Ok(None)
            }
            EpisodeEvent::PHASE_END => {
                let Some(open) = self.open.as_mut().filter(|o| (o.episode, o.attempt) == (e, ev.attempt)) else {
                    tracing::warn!(
                        "END of episode {e} attempt {}, which this learner did not start: ignored",
                        ev.attempt
                    );
                    return Ok(None);
                };
                if open.end.is_none() {
                    open.end = Some((ev.steps, ev.header.stamp));
                    if open.rewards.as_ref().is_some_and(|r| r.len() != ev.steps as usize) {
                        tracing::error!(
                            "episode {e}: END says {} steps, the summary taken before it had {}; dropped",
                            ev.steps,
                            open.rewards.as_ref().map_or(0, Vec::len)
                        );
                        open.rewards = None;
                        self.stats.summaries_ignored += 1;
                    }
                }
                self.try_finish()
            }
            EpisodeEvent::PHASE_ABORT => {
                if self
                    .open
                    .as_ref()
                    .is_some_and(|o| (o.episode, o.attempt) == (e, ev.attempt))
                {
                    self.learner.abort_episode();
                    self.open = None;
                    self.close_stream();
                    tracing::info!("episode {e} aborted ({}): discarded", ev.end_reason);
                } else if self.open.is_none() && self.stream.as_ref().is_some_and(|s| s.episode == e) {
                    // An answer-only stream; an ABORT of another attempt
                    // than the open one must not close that one's stream.
                    self.close_stream();
                }
                Ok(None)
            }
            other => {
                tracing::warn!("episode event with unknown phase {other}: ignored");
                Ok(None)
            }
        }
    }

    /// Stamps restart with every episode: forget the previous episode's keys.
    fn open_stream(&mut self, episode: u32, mode: Mode, start_ns: u64, written: Written) {
        self.stream = Some(Stream::new(episode, mode, start_ns, written));
        self.replay = None;
        self.responder.reset();
        self.sync.reset();
    }

    fn close_stream(&mut self) {
        self.stream = None;
        self.replay = None;
        self.responder.reset();
        self.sync.reset();
    }

    /// The decision of the ended episode once it is complete: END, the
    /// rewards of all its steps, and this learner's answers to all its
    /// samples. Call after answering samples: the END and the summary can
    /// arrive before the last sample (the indicator's reward reaches the
    /// supervisor, which sends END, while the learner's join of that sample
    /// is still incomplete); updating then would close the episode before
    /// its last step is learned, and answer that step with the mean policy.
    pub fn poll_decision(&mut self) -> Result<Option<PolicyUpdate>, String> {
        self.try_finish()
    }

    fn try_finish(&mut self) -> Result<Option<PolicyUpdate>, String> {
        let Some(open) = &self.open else {
            return Ok(None);
        };
        let (Some((steps, end_stamp)), Some(rewards)) = (open.end, &open.rewards) else {
            return Ok(None);
        };
        debug_assert_eq!(rewards.len(), steps as usize, "checked on arrival");
        if self
            .stream
            .as_ref()
            .is_some_and(|s| s.episode == open.episode && s.mode == Mode::Learning && s.answered < steps)
        {
            return Ok(None);
        }
        let (episode, theta_start) = (open.episode, open.theta_start);
        for &r in rewards {
            self.learner.on_reward(r);
        }
        self.stats.rewards += u64::from(steps);
        let d = self.learner.end_episode();
        // END's stamp is that of the episode's last sample.
        let policy = policy_msg(&d, end_stamp);
        let annex = Annex {
            last_decided: episode,
            policy_cdr: hex(&to_cdr(&policy)),
            theta_start: Some(theta_start),
        };
        self.learner
            .set_annex(serde_json::to_value(annex).expect("annex serialises"));
        self.learner.save(&self.run_dir).map_err(|e| {
            format!(
                "cannot write checkpoint {}: {e}",
                checkpoint::path(&self.run_dir).display()
            )
        })?;
        tracing::info!(
            "episode {episode}: {} AR {:.4} GAR {} updates {} failures {}{} θ {:?}",
            policy.reason,
            policy.ar,
            d.gar.map_or("-".to_string(), |g| format!("{g:.4}")),
            policy.updates,
            policy.consecutive_failures,
            if policy.converged { " converged" } else { "" },
            policy.theta
        );
        self.decided = Some(Decided {
            episode,
            policy: policy.clone(),
            theta_start: Some(theta_start),
        });
        self.open = None;
        if let Some(st) = self.stream.as_mut().filter(|s| s.episode == episode) {
            // The simulator may still want the answer to the last sample.
            st.limit = Some(steps);
        }
        Ok(Some(policy))
    }
}

pub fn command_msg(cmd: &Command, stamp: Time) -> JointState {
    JointState {
        header: Header::new(stamp, ""),
        name: cmd.names.iter().map(|n| n.to_string()).collect(),
        position: cmd.positions.to_vec(),
        velocity: Vec::new(),
        effort: Vec::new(),
    }
}

pub fn cpg_msg(s: &CpgSnapshot, stamp: Time) -> CpgState {
    CpgState {
        header: Header::new(stamp, ""),
        episode: s.episode,
        step: s.step,
        z: s.z,
        s: s.s,
        y: s.y,
        tau: s.tau,
        x: s.x,
        u: s.u,
        u_posture: s.u_posture,
        offsets: s.offsets,
    }
}

/// `PolicyUpdate` from the library's decision; `gar` is NaN while there is none.
pub fn policy_msg(d: &PolicyDecision, stamp: Time) -> PolicyUpdate {
    PolicyUpdate {
        header: Header::new(stamp, ""),
        episode: d.episode,
        theta: d.theta.to_vec(),
        w: d.w.to_vec(),
        delta: d.delta.to_vec(),
        ar: d.ar,
        gar: d.gar.unwrap_or(f64::NAN),
        accepted: d.accepted,
        reason: d.reason.as_str().to_string(),
        fisher_rank: d.fisher_rank,
        fisher_condition: d.fisher_condition,
        updates: d.updates,
        consecutive_failures: d.consecutive_failures,
        converged: d.converged,
        episode_cap_reached: d.episode_cap_reached,
    }
}

/// A resumed run continues as if never stopped only if the checkpoint and the
/// supervisor's summary come from the same run as it left them: the summary
/// has a row for every decided episode, or for all but the last (decided, the
/// run stopped before its row). A summary without a checkpoint, or one that
/// does not match it, stops the learner at start rather than learning anew
/// into the old rows or waiting on episodes it takes for done.
fn check_summary_agrees(run_dir: &Path, last_decided: Option<u32>) -> Result<(), String> {
    let summary = run_dir.join(toddler_kit::RUN_SUMMARY_FILE);
    // Rows that end in a newline. A last line without one is a crash's torn
    // write: the supervisor keeps it if it is a whole row (the last decided
    // episode's) and drops it otherwise, so it may count one row more than
    // here, which the check below allows.
    let rows = match std::fs::read(&summary) {
        Ok(bytes) => toddler_kit::summary_rows(&bytes).0.len(),
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => 0,
        Err(e) => return Err(format!("{}: {e}", summary.display())),
    };
    let ck = checkpoint::path(run_dir);
    match last_decided {
        None if rows > 0 => Err(format!(
            "{} has {rows} episode(s) but the learner's checkpoint {} is missing (or has decided none): \
             the run cannot resume as if never stopped (start a new run: another --run-id or --bags)",
            summary.display(),
            ck.display()
        )),
        Some(last) if rows != last as usize + 1 && rows != last as usize => Err(format!(
            "the checkpoint {} has decided episodes 0..={last}, but {} has {rows} episode(s): they are not \
             of one run as it stopped (start a new run: another --run-id or --bags)",
            ck.display(),
            summary.display()
        )),
        _ => Ok(()),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::{JOINT_NAMES, LearnerConfig, SensorInput};
    use std::path::Path;
    use toddler_msgs::ros::Quaternion;

    const SEED: u64 = 3;
    const MS10: u64 = 10_000_000;

    fn cfg(dir: &Path) -> NodeConfig {
        NodeConfig {
            learner: LearnerConfig::default(),
            seed: SEED,
            run_dir: dir.to_path_buf(),
            limits: JointLimits::builtin(),
        }
    }

    fn start(dir: &Path) -> (LearnerNode, Option<PolicyUpdate>) {
        LearnerNode::start(cfg(dir)).unwrap()
    }

    /// The supervisor's summary with `n` rows, as a resumed run finds it.
    fn summary_rows(dir: &Path, n: usize) {
        std::fs::write(dir.join(toddler_kit::RUN_SUMMARY_FILE), "{}\n".repeat(n)).unwrap();
    }

    /// The three messages of step k and the `SensorInput` they stand for.
    fn sample(k: u64) -> (JointState, Imu, FootPressure, SensorInput) {
        let stamp = Time::from_nanos(k * MS10);
        let x = k as f64 * 0.01;
        let input = SensorInput {
            hip_pitch: [-0.45 + x, -0.45 - x],
            knee_pitch: [0.7 + x, 0.7],
            ankle_pitch: [-0.35, -0.35 - x],
            torso_pitch: 0.02 * (k as f64).sin(),
            contact: [!k.is_multiple_of(3), true],
        };
        let mut position = vec![0.0; 12];
        for leg in 0..2 {
            position[6 * leg + 2] = input.hip_pitch[leg];
            position[6 * leg + 3] = input.knee_pitch[leg];
            position[6 * leg + 4] = input.ankle_pitch[leg];
        }
        let js = JointState {
            header: Header::new(stamp, ""),
            name: JOINT_NAMES.iter().rev().map(|n| n.to_string()).collect(),
            position: position.into_iter().rev().collect(),
            ..Default::default()
        };
        let (s, c) = (input.torso_pitch / 2.0).sin_cos();
        let imu = Imu {
            header: Header::new(stamp, "torso"),
            orientation: Quaternion {
                x: 0.0,
                y: s,
                z: 0.0,
                w: c,
            },
            ..Default::default()
        };
        let feet = FootPressure {
            header: Header::new(stamp, ""),
            left_contact: input.contact[0],
            right_contact: input.contact[1],
            ..Default::default()
        };
        (js, imu, feet, input)
    }

    /// Feeds step k's three messages (imu first: arrival order is free).
    fn feed(node: &mut LearnerNode, k: u64) -> Option<Answer> {
        let (js, imu, feet, _) = sample(k);
        assert!(node.on_sensor(Sensor::Imu(imu)).is_none());
        assert!(node.on_sensor(Sensor::Feet(feet)).is_none());
        node.on_sensor(Sensor::Joints(js))
    }

    fn event(phase: u8, episode: u32, steps: u32) -> EpisodeEvent {
        let stamp = Time::from_nanos(steps.saturating_sub(1) as u64 * MS10);
        EpisodeEvent {
            header: Header::new(stamp, ""),
            episode,
            phase,
            steps,
            ..Default::default()
        }
    }

    /// `ev` for the episode's first retry (attempt 1).
    fn retry(ev: EpisodeEvent) -> EpisodeEvent {
        EpisodeEvent { attempt: 1, ..ev }
    }

    /// The indicator's summary of an episode of `steps` steps: r = 0.5 + 0.1 k.
    fn summary(episode: u32, steps: u32) -> EpisodeSummary {
        EpisodeSummary {
            header: Header::new(Time::from_nanos(steps.saturating_sub(1) as u64 * MS10), ""),
            episode,
            steps,
            rewards: (0..steps).map(|k| 0.5 + 0.1 * k as f64).collect(),
            ..Default::default()
        }
    }

    fn bytes(p: &PolicyUpdate) -> Vec<u8> {
        to_cdr(p)
    }

    /// Runs episode `e` of `steps` steps to its decision.
    fn episode(node: &mut LearnerNode, e: u32, steps: u32) -> PolicyUpdate {
        assert!(
            node.on_event(&event(EpisodeEvent::PHASE_START, e, 0))
                .unwrap()
                .is_none()
        );
        for k in 0..steps {
            feed(node, k as u64).expect("answered");
        }
        assert!(node.on_summary(&summary(e, steps)).unwrap().is_none());
        node.on_event(&event(EpisodeEvent::PHASE_END, e, steps))
            .unwrap()
            .expect("decided")
    }

    /// END and the summary before the learner's join of the last sample
    /// (the supervisor hears the indicator first): the decision waits for
    /// that sample, which is answered by the exploring policy of the
    /// episode, exactly as when it comes first.
    #[test]
    fn decision_waits_for_the_answer_to_the_last_sample() {
        let steps = 5;
        let in_order = {
            let dir = tempfile::tempdir().unwrap();
            let (mut node, _) = start(dir.path());
            let last = {
                assert!(
                    node.on_event(&event(EpisodeEvent::PHASE_START, 0, 0))
                        .unwrap()
                        .is_none()
                );
                let mut last = None;
                for k in 0..steps {
                    last = feed(&mut node, k as u64);
                }
                assert!(node.on_summary(&summary(0, steps)).unwrap().is_none());
                last.unwrap()
            };
            let p = node
                .on_event(&event(EpisodeEvent::PHASE_END, 0, steps))
                .unwrap()
                .expect("decided");
            (last, bytes(&p))
        };
        let dir = tempfile::tempdir().unwrap();
        let (mut node, _) = start(dir.path());
        assert!(
            node.on_event(&event(EpisodeEvent::PHASE_START, 0, 0))
                .unwrap()
                .is_none()
        );
        for k in 0..steps - 1 {
            feed(&mut node, k as u64).expect("answered");
        }
        assert!(node.on_summary(&summary(0, steps)).unwrap().is_none());
        assert!(
            node.on_event(&event(EpisodeEvent::PHASE_END, 0, steps))
                .unwrap()
                .is_none(),
            "decided before the last answer"
        );
        assert!(node.poll_decision().unwrap().is_none());
        let last = feed(&mut node, (steps - 1) as u64).expect("last sample answered");
        assert_eq!(last, in_order.0, "last answer as in order (exploring, same RNG draw)");
        let p = node.poll_decision().unwrap().expect("decided after the last answer");
        assert_eq!(bytes(&p), in_order.1, "same decision as in order");
        assert!(node.poll_decision().unwrap().is_none(), "decided once");
    }

    #[test]
    fn answers_each_stamp_once_and_repeats_from_cache() {
        let dir = tempfile::tempdir().unwrap();
        let (mut node, republish) = start(dir.path());
        assert!(republish.is_none());
        assert!(feed(&mut node, 0).is_none(), "before PHASE_START: not answered");
        node.on_event(&event(EpisodeEvent::PHASE_START, 0, 0)).unwrap();
        let a0 = feed(&mut node, 0).expect("answered after START (the sim's re-send)");
        assert_eq!(a0.0.header.stamp, Time::from_nanos(0));
        assert_eq!(a0.0.name, JOINT_NAMES.map(String::from).to_vec());
        assert_eq!(
            (a0.1.episode, a0.1.step, a0.1.header.stamp),
            (0, 0, Time::from_nanos(0))
        );
        // One duplicate topic is not a re-send yet; the full set is, answered from cache.
        let (js, imu, feet, _) = sample(0);
        assert!(node.on_sensor(Sensor::Joints(js)).is_none());
        assert!(node.on_sensor(Sensor::Imu(imu)).is_none());
        assert_eq!(node.on_sensor(Sensor::Feet(feet)), Some(a0.clone()));
        assert_eq!(feed(&mut node, 0), Some(a0.clone()));
        let a1 = feed(&mut node, 1).expect("next step");
        assert!(feed(&mut node, 0).is_none(), "older than the last answered stamp");
        assert_eq!(feed(&mut node, 1), Some(a1.clone()));
        let s = node.stats();
        assert_eq!((s.answered, s.repeated, s.stale, s.outside_episode), (2, 3, 3, 3));

        // The duplicates did not advance anything: the same as the library driven directly.
        let mut reference = Learner::new(LearnerConfig::default(), SEED).unwrap();
        reference.begin_episode(0);
        for (k, a) in [(0, &a0), (1, &a1)] {
            let (cmd, snap) = reference.on_sensors(&sample(k).3);
            assert_eq!(a.0.position, cmd.positions.to_vec());
            assert_eq!(a.1, cpg_msg(&snap, Time::from_nanos(k * MS10)));
        }
    }

    #[test]
    fn samples_out_of_sequence_are_not_answered() {
        let dir = tempfile::tempdir().unwrap();
        let (mut node, _) = start(dir.path());
        node.on_event(&event(EpisodeEvent::PHASE_START, 0, 0)).unwrap();
        // Joined an episode under way (a restart mid-episode): step 5 first.
        assert!(feed(&mut node, 5).is_none());
        assert_eq!(node.stats().refused, 1);
        // A sample without the learner's joints is refused too.
        node.on_event(&event(EpisodeEvent::PHASE_ABORT, 0, 0)).unwrap();
        node.on_event(&event(EpisodeEvent::PHASE_START, 0, 0)).unwrap();
        let (mut js, imu, feet, _) = sample(0);
        let i = js.name.iter().position(|n| n == "LHipPitch").unwrap();
        js.name[i] = "Other".into();
        assert!(node.on_sample(0, &js, &imu, &feet).is_none());
        assert_eq!(node.stats().refused, 2);
    }

    /// A retry keeps its episode's stamps. A sample of the aborted attempt
    /// that comes late (its sender was stopped and continued), stamped
    /// later than the retry's first step, is refused, and does not make the
    /// retry's real steps look stale.
    #[test]
    fn a_late_sample_of_an_aborted_attempt_does_not_block_the_retry() {
        let dir = tempfile::tempdir().unwrap();
        let (mut node, _) = start(dir.path());
        node.on_event(&event(EpisodeEvent::PHASE_START, 0, 0)).unwrap();
        for k in 0..3 {
            feed(&mut node, k).expect("attempt 0 answered");
        }
        node.on_event(&event(EpisodeEvent::PHASE_ABORT, 0, 3)).unwrap();
        node.on_event(&retry(event(EpisodeEvent::PHASE_START, 0, 0))).unwrap();
        assert!(feed(&mut node, 7).is_none(), "attempt 0's step 7, late");
        assert_eq!(node.stats().refused, 1, "refused once, not once per topic");
        for k in 0..3 {
            feed(&mut node, k).expect("the retry's steps answered");
        }
    }

    /// A learner restarted mid-attempt (its START from the history, its first
    /// sample a re-send of a later step) answers none of that attempt, not
    /// even the retry's first step when that comes before the ABORT: taken
    /// for this attempt's, it would leave the retry waiting for a step
    /// already answered. The retry, started live, is answered from step 0.
    #[test]
    fn an_attempt_under_way_before_the_learner_started_is_not_answered() {
        let dir = tempfile::tempdir().unwrap();
        let (mut node, _) = start(dir.path());
        let history = event(EpisodeEvent::PHASE_START, 0, 0);
        node.on_event_written(&history, Written::BeforeStart).unwrap();
        assert!(feed(&mut node, 15).is_none(), "the stalled step, re-sent");
        assert!(feed(&mut node, 0).is_none(), "the retry's step 0, ahead of its ABORT");
        assert!(feed(&mut node, 1).is_none());
        assert_eq!(node.stats().refused, 3);
        node.on_event(&event(EpisodeEvent::PHASE_ABORT, 0, 15)).unwrap();
        node.on_event(&retry(event(EpisodeEvent::PHASE_START, 0, 0))).unwrap();
        for k in 0..3 {
            feed(&mut node, k).expect("the retry's steps answered");
        }
    }

    /// A START from the history whose first sample is its first step (the
    /// learner joined before the attempt's first step) is answered as usual.
    #[test]
    fn a_start_from_the_history_is_answered_from_its_first_step() {
        let dir = tempfile::tempdir().unwrap();
        let (mut node, _) = start(dir.path());
        let history = event(EpisodeEvent::PHASE_START, 0, 0);
        node.on_event_written(&history, Written::BeforeStart).unwrap();
        for k in 0..3 {
            feed(&mut node, k).expect("answered");
        }
        assert_eq!(node.stats().refused, 0);
    }

    #[test]
    fn decides_once_a_usable_summary_is_in_and_checkpoints() {
        let dir = tempfile::tempdir().unwrap();
        let (mut node, _) = start(dir.path());
        node.on_event(&event(EpisodeEvent::PHASE_START, 0, 0)).unwrap();
        for k in 0..3 {
            feed(&mut node, k).unwrap();
        }
        // Another episode's, one with a reward short, one with a NaN: ignored.
        let short = EpisodeSummary {
            rewards: vec![0.5, 0.6],
            ..summary(0, 3)
        };
        let mut nan = summary(0, 3);
        nan.rewards[1] = f64::NAN;
        for s in [summary(7, 3), short, nan] {
            assert!(node.on_summary(&s).unwrap().is_none());
        }
        assert_eq!(node.stats().summaries_ignored, 3);
        assert!(
            node.on_event(&event(EpisodeEvent::PHASE_END, 0, 3)).unwrap().is_none(),
            "no usable summary yet"
        );
        assert!(!checkpoint::path(dir.path()).exists());
        let p = node.on_summary(&summary(0, 3)).unwrap().expect("decided");
        assert_eq!(
            (p.episode, p.header.stamp),
            (0, Time::from_nanos(2 * MS10)),
            "stamp of the last sample"
        );
        assert_eq!(p.reason, "too_few_episodes");
        assert!(!p.accepted);
        assert!((p.ar - (0.5 + 0.6 + 0.7) / 3.0).abs() < 1e-12, "{}", p.ar);
        assert_eq!(p.theta, LearnerConfig::default().actor.initial_theta.to_vec());
        assert!(checkpoint::path(dir.path()).exists());
        assert_eq!(node.stats().rewards, 3);
        // A late copy changes nothing; the last sample is still answered from cache.
        assert!(node.on_summary(&summary(0, 3)).unwrap().is_none());
        assert_eq!(node.stats().rewards, 3);
        assert!(feed(&mut node, 2).is_some());
        assert!(feed(&mut node, 3).is_none(), "beyond the episode's steps");
        assert!(node.learner().theta() == &LearnerConfig::default().actor.initial_theta);
    }

    /// The same return as from per-step rewards: the learner's discounted
    /// sum over the summary's rewards in step order, bit for bit.
    #[test]
    fn the_summary_gives_the_return_of_its_rewards_in_step_order() {
        let dir = tempfile::tempdir().unwrap();
        // Discounted (the default, γ = 1, would not see the order).
        let mut learner = LearnerConfig::default();
        learner.learning.gamma = 0.5;
        let (mut node, _) = LearnerNode::start(NodeConfig {
            learner: learner.clone(),
            ..cfg(dir.path())
        })
        .unwrap();
        let p = episode(&mut node, 0, 4);
        let direct = |rewards: Vec<f64>| {
            let mut reference = Learner::new(learner.clone(), SEED).unwrap();
            reference.begin_episode(0);
            reference.plan_episode_length(0);
            // As the per-step `reward` reader did: each step's r after its sample.
            for (k, r) in rewards.into_iter().enumerate() {
                reference.on_sensors(&sample(k as u64).3);
                reference.on_reward(r);
            }
            let d = reference.end_episode();
            (reference, d)
        };
        let (reference, d) = direct(summary(0, 4).rewards);
        assert_eq!(bytes(&p), bytes(&policy_msg(&d, Time::from_nanos(3 * MS10))));
        assert!(node.learner().statistics() == reference.statistics(), "the same return");
        let (reversed, _) = direct(summary(0, 4).rewards.into_iter().rev().collect());
        assert!(
            reversed.statistics() != reference.statistics(),
            "the order counts (discounting), so the comparison above can fail"
        );
    }

    /// A summary whose steps are not the END's (e.g. from an indicator that
    /// restarted and did not score the episode) is not learned from, and
    /// does not keep out the right one, whichever comes first.
    #[test]
    fn a_summary_that_disagrees_with_the_end_is_not_learned_from() {
        for end_first in [true, false] {
            let dir = tempfile::tempdir().unwrap();
            let (mut node, _) = start(dir.path());
            node.on_event(&event(EpisodeEvent::PHASE_START, 0, 0)).unwrap();
            feed(&mut node, 0).unwrap();
            feed(&mut node, 1).unwrap();
            let end = event(EpisodeEvent::PHASE_END, 0, 2);
            if end_first {
                assert!(node.on_event(&end).unwrap().is_none());
                assert!(node.on_summary(&summary(0, 0)).unwrap().is_none());
            } else {
                assert!(node.on_summary(&summary(0, 0)).unwrap().is_none());
                assert!(node.on_event(&end).unwrap().is_none());
            }
            assert!(node.poll_decision().unwrap().is_none());
            assert!(!checkpoint::path(dir.path()).exists());
            assert_eq!((node.stats().rewards, node.stats().summaries_ignored), (0, 1));
            let p = node
                .on_summary(&summary(0, 2))
                .unwrap()
                .expect("the right summary decides");
            assert!((p.ar - 0.55).abs() < 1e-12, "its rewards: {}", p.ar);
        }
    }

    #[test]
    fn a_resume_whose_summary_does_not_match_the_checkpoint_is_refused() {
        let dir = tempfile::tempdir().unwrap();
        // Rows but no checkpoint: learning would start anew into the old rows.
        summary_rows(dir.path(), 3);
        let e = LearnerNode::start(cfg(dir.path())).err().unwrap();
        assert!(e.contains("3 episode(s)") && e.contains("is missing"), "{e}");
        std::fs::remove_file(dir.path().join(toddler_kit::RUN_SUMMARY_FILE)).unwrap();
        let (mut node, _) = start(dir.path());
        episode(&mut node, 0, 4);
        episode(&mut node, 1, 4);
        drop(node);
        // Decided 0..=1: a summary of 2 rows, or 1 (stopped before the last
        // row), resumes; none, or 3, is another run's.
        for (n, ok) in [(2, true), (1, true), (0, false), (3, false)] {
            summary_rows(dir.path(), n);
            match LearnerNode::start(cfg(dir.path())) {
                Ok(_) => assert!(ok, "{n} rows accepted"),
                Err(e) => assert!(!ok && e.contains("decided episodes 0..=1"), "{n} rows: {e}"),
            }
        }
        // A torn last line (no newline: a crash mid-write, or garbage after a
        // power loss) is not counted.
        let path = dir.path().join(toddler_kit::RUN_SUMMARY_FILE);
        for tail in ["{\"episode\": 2, \"se", "\0\0\0\0"] {
            std::fs::write(&path, format!("{{}}\n{{}}\n{tail}")).unwrap();
            assert!(LearnerNode::start(cfg(dir.path())).is_ok(), "2 rows and {tail:?}");
            std::fs::write(&path, format!("{{}}\n{{}}\n{{}}\n{tail}")).unwrap();
            assert!(LearnerNode::start(cfg(dir.path())).is_err(), "3 rows and {tail:?}");
        }
    }

    #[test]
    fn restart_repeats_the_decision_and_never_learns_twice() {
        let dir = tempfile::tempdir().unwrap();
        let (mut node, _) = start(dir.path());
        episode(&mut node, 0, 4);
        let p1 = episode(&mut node, 1, 5);
        let file = fs_read(dir.path());
        drop(node);

        summary_rows(dir.path(), 2);
        let (mut node, republish) = start(dir.path());
        assert_eq!(bytes(&republish.expect("re-published at start")), bytes(&p1));
        assert_eq!(node.last_decided(), Some(1));
        // The transient-local replay of old events: nothing is learned again.
        for (phase, e, steps) in [(EpisodeEvent::PHASE_START, 0, 0), (EpisodeEvent::PHASE_END, 0, 4)] {
            assert!(node.on_event(&event(phase, e, steps)).unwrap().is_none());
        }
        let again = node
            .on_event(&event(EpisodeEvent::PHASE_START, 1, 0))
            .unwrap()
            .expect("decision repeated");
        assert_eq!(bytes(&again), bytes(&p1));
        let again = node
            .on_event(&event(EpisodeEvent::PHASE_END, 1, 5))
            .unwrap()
            .expect("decision repeated");
        assert_eq!(bytes(&again), bytes(&p1));
        assert!(node.on_summary(&summary(1, 5)).unwrap().is_none());
        assert_eq!(fs_read(dir.path()), file, "checkpoint untouched");
        assert_eq!(node.stats().replayed_events, 4);
        assert!(feed(&mut node, 0).is_none(), "no episode open");

        // The next episode learns as usual, its stamps starting at 0 again.
        let p2 = episode(&mut node, 2, 3);
        assert_eq!(p2.episode, 2);
        assert_ne!(fs_read(dir.path()), file);
    }

    /// A re-run of the last decided episode (the supervisor missed the
    /// decision, or the run stopped before the supervisor recorded it) is
    /// answered exactly as the episode was, by this node and by one resumed
    /// from its checkpoint, although θ moved at the decision; nothing is
    /// learned twice.
    #[test]
    fn rerun_of_a_decided_episode_is_answered_as_the_episode_was() {
        let dir = tempfile::tempdir().unwrap();
        let mut learner = LearnerConfig::default();
        learner.learning.min_episodes = 1;
        let config = || NodeConfig {
            learner: learner.clone(),
            ..cfg(dir.path())
        };
        let (mut node, _) = LearnerNode::start(config()).unwrap();
        const STEPS: u32 = 4;
        // Episodes whose rewards grow, until one moves θ.
        let (e, answers, decision) = (0..20)
            .find_map(|e| {
                node.on_event(&event(EpisodeEvent::PHASE_START, e, 0)).unwrap();
                let answers: Vec<Answer> = (0..STEPS as u64).map(|k| feed(&mut node, k).unwrap()).collect();
                let mut s = summary(e, STEPS);
                s.rewards.iter_mut().for_each(|r| *r *= 1.0 + e as f64);
                node.on_summary(&s).unwrap();
                let p = node
                    .on_event(&event(EpisodeEvent::PHASE_END, e, STEPS))
                    .unwrap()
                    .unwrap();
                p.accepted.then_some((e, answers, p))
            })
            .expect("an update within 20 episodes");
        assert!(decision.delta.iter().any(|d| *d != 0.0), "θ moved");
        let file = fs_read(dir.path());
        let rerun = |node: &mut LearnerNode| {
            let again = node.on_event(&event(EpisodeEvent::PHASE_START, e, 0)).unwrap();
            assert_eq!(bytes(&again.expect("decision repeated")), bytes(&decision));
            let answers: Vec<Answer> = (0..STEPS as u64)
                .map(|k| feed(node, k).expect("the re-run steps"))
                .collect();
            assert!(node.on_summary(&summary(e, STEPS)).unwrap().is_none());
            assert!(
                node.on_event(&event(EpisodeEvent::PHASE_END, e, STEPS))
                    .unwrap()
                    .is_some()
            );
            assert!(feed(node, STEPS as u64).is_none(), "stream closed");
            answers
        };
        let same = |a: &[Answer], b: &[Answer]| a.iter().zip(b).all(|(x, y)| to_cdr(x) == to_cdr(y));
        assert!(
            same(&rerun(&mut node), &answers),
            "this node re-runs the episode as it ran"
        );
        // The run stopped before the supervisor wrote episode e's row.
        summary_rows(dir.path(), e as usize);
        let (mut resumed, _) = LearnerNode::start(config()).unwrap();
        assert!(same(&rerun(&mut resumed), &answers), "a resumed node too");
        assert_eq!(fs_read(dir.path()), file, "nothing learned twice");
    }

    /// A learner restarted after END of attempt 0 joins the retry (attempt
    /// 1): the summary of attempt 0, still in the transient-local history,
    /// reaches it first and must not be taken for the retry's.
    #[test]
    fn a_summary_of_another_attempt_is_not_this_ones() {
        let dir = tempfile::tempdir().unwrap();
        let (mut node, _) = start(dir.path());
        node.on_event(&retry(event(EpisodeEvent::PHASE_START, 0, 0))).unwrap();
        let stale = EpisodeSummary {
            rewards: vec![9.0; 2],
            ..summary(0, 2)
        };
        assert!(node.on_summary(&stale).unwrap().is_none());
        assert_eq!(node.stats().summaries_ignored, 1, "attempt 0's summary ignored");
        feed(&mut node, 0).expect("answered");
        // Attempt 0 ended after 1 step: taken for the retry's END, it would
        // make the retry's 2-step summary disagree.
        assert!(
            node.on_event(&event(EpisodeEvent::PHASE_END, 0, 1)).unwrap().is_none(),
            "END of attempt 0: not the open attempt"
        );
        assert!(
            node.on_event(&event(EpisodeEvent::PHASE_ABORT, 0, 0))
                .unwrap()
                .is_none(),
            "ABORT of attempt 0: the retry goes on"
        );
        feed(&mut node, 1).expect("the retry is still answered");
        assert!(
            node.on_event(&retry(event(EpisodeEvent::PHASE_END, 0, 2)))
                .unwrap()
                .is_none()
        );
        let p = node
            .on_summary(&EpisodeSummary {
                attempt: 1,
                ..summary(0, 2)
            })
            .unwrap()
            .expect("decided on the retry's own summary");
        assert!((p.ar - 0.55).abs() < 1e-12, "the retry's rewards (0.5, 0.6): {}", p.ar);
    }

    #[test]
    fn abort_discards_the_episode() {
        let dir = tempfile::tempdir().unwrap();
        let (mut node, _) = start(dir.path());
        node.on_event(&event(EpisodeEvent::PHASE_START, 0, 0)).unwrap();
        feed(&mut node, 0).unwrap();
        assert!(node.on_summary(&summary(0, 1)).unwrap().is_none());
        assert!(
            node.on_event(&event(EpisodeEvent::PHASE_ABORT, 0, 0))
                .unwrap()
                .is_none()
        );
        assert!(feed(&mut node, 1).is_none());
        assert!(
            node.on_event(&event(EpisodeEvent::PHASE_END, 0, 1)).unwrap().is_none(),
            "END after ABORT: ignored"
        );
        assert!(!checkpoint::path(dir.path()).exists());
        // The retry, same index, from step 0.
        let p = episode(&mut node, 0, 2);
        assert!((p.ar - 0.55).abs() < 1e-12, "only the retry's rewards: {}", p.ar);
    }

    #[test]
    fn duplicate_start_is_harmless_and_a_new_start_drops_the_open_episode() {
        let dir = tempfile::tempdir().unwrap();
        let (mut node, _) = start(dir.path());
        node.on_event(&event(EpisodeEvent::PHASE_START, 0, 0)).unwrap();
        node.on_event(&event(EpisodeEvent::PHASE_START, 0, 0)).unwrap();
        let a = feed(&mut node, 0).unwrap();
        let mut reference = Learner::new(LearnerConfig::default(), SEED).unwrap();
        reference.begin_episode(0);
        assert_eq!(
            a.0.position,
            reference.on_sensors(&sample(0).3).0.positions.to_vec(),
            "one begin_episode"
        );
        node.on_event(&event(EpisodeEvent::PHASE_START, 1, 0)).unwrap();
        assert!(node.on_summary(&summary(0, 1)).unwrap().is_none());
        assert!(feed(&mut node, 0).is_some(), "episode 1 from its step 0");
        assert!(node.on_summary(&summary(1, 1)).unwrap().is_none());
        let p = node.on_event(&event(EpisodeEvent::PHASE_END, 1, 1)).unwrap().unwrap();
        assert_eq!(p.episode, 1);
    }

    #[test]
    fn mismatched_or_corrupt_checkpoint_is_an_error_naming_the_file() {
        let dir = tempfile::tempdir().unwrap();
        let (mut node, _) = start(dir.path());
        episode(&mut node, 0, 2);
        let path = checkpoint::path(dir.path()).display().to_string();
        let e = LearnerNode::start(NodeConfig {
            seed: SEED + 1,
            ..cfg(dir.path())
        })
        .err()
        .unwrap();
        assert!(e.contains(&path) && e.contains("seed"), "{e}");
        let other = NodeConfig {
            learner: LearnerConfig::paper(),
            ..cfg(dir.path())
        };
        let e = LearnerNode::start(other).err().unwrap();
        assert!(e.contains(&path) && e.contains("different configuration"), "{e}");
        std::fs::write(checkpoint::path(dir.path()), b"{}\n{}").unwrap();
        let e = LearnerNode::start(cfg(dir.path())).err().unwrap();
        assert!(e.contains(&path) && !e.contains('\n'), "{e}");
    }

    #[test]
    fn hex_round_trips() {
        let b: Vec<u8> = (0..=255).collect();
        assert_eq!(unhex(&hex(&b)).unwrap(), b);
        assert!(unhex("abc").is_none() && unhex("zz").is_none());
    }

    /// Commands leave saturated to the URDF's limits, and are counted: with
    /// every leg joint limited to [0, 0.1] rad, each target is the built-in
    /// model's target clamped to that range (the same seed explores alike).
    #[test]
    fn commands_are_saturated_to_the_joint_limits() {
        let joints: String = JOINT_NAMES
            .iter()
            .map(|n| {
                format!(
                    r#"<joint name="{n}" type="revolute"><parent link="base"/><child link="{n}_link"/>
                    <limit lower="0" upper="0.1" effort="1" velocity="1"/></joint><link name="{n}_link"/>"#
                )
            })
            .collect();
        let urdf = format!(r#"<robot name="narrow"><link name="base"/>{joints}</robot>"#);
        let (d1, d2) = (tempfile::tempdir().unwrap(), tempfile::tempdir().unwrap());
        let (mut narrow, _) = LearnerNode::start(NodeConfig {
            limits: JointLimits::from_urdf(&urdf).unwrap(),
            ..cfg(d1.path())
        })
        .unwrap();
        let (mut wide, _) = start(d2.path());
        let mut outside = 0;
        for node in [&mut narrow, &mut wide] {
            node.on_event(&event(EpisodeEvent::PHASE_START, 0, 0)).unwrap();
        }
        for k in 0..5 {
            let (cmd, _) = feed(&mut narrow, k).expect("answered");
            let (reference, _) = feed(&mut wide, k).expect("answered");
            for (p, r) in cmd.position.iter().zip(&reference.position) {
                assert_eq!(
                    *p,
                    r.clamp(0.0, 0.1),
                    "{:?} from {:?}",
                    cmd.position,
                    reference.position
                );
                outside += u64::from(!(0.0..=0.1).contains(r));
            }
        }
        assert_eq!(
            wide.stats().saturated,
            0,
            "StandInit and its offsets are within the NAO's limits"
        );
        assert!(outside >= 5 * 4, "hips and knees leave [0, 0.1] every step");
        assert_eq!(narrow.stats().saturated, outside);
    }

    fn fs_read(dir: &Path) -> Vec<u8> {
        std::fs::read(checkpoint::path(dir)).unwrap()
    }
}
