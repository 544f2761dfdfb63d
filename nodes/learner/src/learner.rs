//! The façade a node (or a test) drives: one call per sensor sample, one per reward,
//! one per episode boundary. No DDS, no clock: everything advances with the calls, so
//! the same seed and inputs give the same outputs, bit for bit.

use std::io;
use std::path::Path;

use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};

use crate::actor::{Actor, N_POLICY, N_THETA, THETA9, Theta};
use crate::checkpoint::{self, CheckpointError};
use crate::config::{ArHorizon, ConfigError, LearnerConfig, ReturnKind, SlopeChange};
use crate::cpg::{Cpg, CpgState, N_OFFSETS};
use crate::enac::{Enac, Ridge};
use crate::motorneuron::N_NEURONS;
use crate::sensor_neuron::{SensorInput, feedback};
use crate::update_rule::{Finish, Gate, UpdateRule};

/// NAOqi leg joint names, the order of [`Command::positions`].
pub const JOINT_NAMES: [&str; 12] = [
    "LHipYawPitch",
    "LHipRoll",
    "LHipPitch",
    "LKneePitch",
    "LAnklePitch",
    "LAnkleRoll",
    "RHipYawPitch",
    "RHipRoll",
    "RHipPitch",
    "RKneePitch",
    "RAnklePitch",
    "RAnkleRoll",
];

/// Absolute joint position targets (rad) = StandInit + CPG offsets.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Command {
    pub names: &'static [&'static str; 12],
    pub positions: [f64; 12],
}

/// The CPG and actor state of one control step, field for field `CpgState.msg`.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct CpgSnapshot {
    pub episode: u32,
    pub step: u32,
    pub z: [f64; 4],
    pub s: [f64; 4],
    pub y: [f64; N_NEURONS],
    pub tau: [f64; N_NEURONS],
    pub x: [f64; N_NEURONS],
    pub u: [f64; N_NEURONS],
    pub u_posture: [f64; 2],
    pub offsets: [f64; N_OFFSETS],
}

/// Why θ did or did not move after an episode (`PolicyUpdate.msg`'s `reason`).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Reason {
    Accepted,
    ArNotAboveGar,
    /// Fewer than `min_episodes` episodes: the regression is solved and reported, θ
    /// stays (not counted as a failure).
    TooFewEpisodes,
    /// More episodes of this evaluation are to come (`episodes_per_evaluation` > 1).
    Evaluating,
    /// Learning has stopped (converged or episode cap); θ is frozen.
    Finished,
    /// The episode had no reward: it leaves no trace, like an aborted one.
    NoRewards,
    /// `end_episode` without `begin_episode`.
    NoEpisode,
}

impl Reason {
    pub fn as_str(self) -> &'static str {
        match self {
            Reason::Accepted => "accepted",
            Reason::ArNotAboveGar => "ar_not_above_gar",
            Reason::TooFewEpisodes => "too_few_episodes",
            Reason::Evaluating => "evaluating",
            Reason::Finished => "finished",
            Reason::NoRewards => "no_rewards",
            Reason::NoEpisode => "no_episode",
        }
    }
}

/// The learner's decision after an episode, field for field `PolicyUpdate.msg`. `w`, `fisher_rank`, `fisher_condition` are zero when
/// no regression was solved (reasons `evaluating`, `finished`, `no_rewards`,
/// `no_episode`).
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct PolicyDecision {
    pub episode: u32,
    /// θ after this episode.
    pub theta: Theta,
    /// Natural gradient; its θ9 entry is the critic's terminal weight estimate.
    pub w: Theta,
    /// Change applied to θ (zero unless accepted).
    pub delta: Theta,
    pub ar: f64,
    /// `None` until one evaluation has completed.
    pub gar: Option<f64>,
    pub accepted: bool,
    pub reason: Reason,
    pub fisher_rank: u32,
    pub fisher_condition: f64,
    pub updates: u32,
    pub consecutive_failures: u32,
    /// K consecutive failures reached.
    pub converged: bool,
    /// The episode cap reached.
    pub episode_cap_reached: bool,
}

/// One episode in progress.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
struct EpisodeRun {
    index: u32,
    step: u32,
    u_posture: [f64; 2],
    /// φ = Σ_t ∇θ log π(U_t|X_t), posture term included once.
    phi: [f64; N_POLICY],
    /// Σ_l γ^l r_l and γ^l of the next reward.
    ret: f64,
    discount: f64,
    rewards: u32,
    /// Left hip pitch of the latest sample: F of the terminal basis ψ = 0.1·F.
    last_hip_pitch: f64,
    /// Planned length in steps (`ArHorizon::Planned`), if the caller said.
    #[serde(default)]
    planned_steps: Option<u32>,
}

/// Everything that changes, i.e. everything a checkpoint holds.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub(crate) struct LearnerState {
    pub(crate) cfg: LearnerConfig,
    seed: u64,
    theta: Theta,
    cpg: CpgState,
    enac: Enac,
    rule: UpdateRule,
    /// The slope (rad) of the current task; `None` before the first
    /// [`set_slope`](Learner::set_slope) (and in older checkpoints).
    #[serde(default)]
    slope: Option<f64>,
    episode: Option<EpisodeRun>,
    /// Opaque data of the node that drives the learner (the `learner` binary keeps
    /// its last published decision here), saved in the same atomic write as the rest
    /// so that the two can never disagree. Absent from the file when `None`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    annex: Option<serde_json::Value>,
}

/// CPG + actor + eNAC critic.
pub struct Learner {
    state: LearnerState,
    cpg: Cpg,
    actor: Actor,
    /// Not in the checkpoint: [`begin_episode`](Self::begin_episode) sets it
    /// from the seed and the episode index, and checkpoints are written
    /// between episodes.
    rng: ChaCha8Rng,
}

impl Learner {
    /// A fresh learner at the configured initial θ. All randomness comes from
    /// ChaCha8 seeded with `seed`, one stream per episode index.
    pub fn new(cfg: LearnerConfig, seed: u64) -> Result<Self, ConfigError> {
        cfg.validate()?;
        let cpg = Cpg::new(&cfg.cpg);
        let state = LearnerState {
            seed,
            theta: cfg.actor.initial_theta,
            cpg: cpg.start_state(),
            enac: Enac::new(N_POLICY, 1),
            rule: UpdateRule::default(),
            slope: None,
            episode: None,
            annex: None,
            cfg,
        };
        Ok(Self::from_state(state))
    }

    fn from_state(state: LearnerState) -> Self {
        Self {
            cpg: Cpg::new(&state.cfg.cpg),
            actor: Actor::new(&state.cfg.actor),
            rng: ChaCha8Rng::seed_from_u64(state.seed),
            state,
        }
    }

    /// The slope the next episodes run on. A different slope from the last one
    /// starts a new task of the update rule under `SlopeChange::NewTask` (see
    /// [`UpdateRule::new_task`]); returns whether it did. The same slope again
    /// (a retried episode, the next episode) changes nothing.
    pub fn set_slope(&mut self, slope: f64) -> bool {
        let st = &mut self.state;
        let new_task = st.slope.is_some_and(|s| s != slope) && st.cfg.learning.slope_change == SlopeChange::NewTask;
        if new_task {
            st.rule.new_task();
        }
        st.slope = Some(slope);
        new_task
    }

    /// Starts episode `episode`: resets the CPG to its start state and draws the
    /// posture terms U_p for the whole episode. An episode still open is dropped
    /// as by [`abort_episode`](Self::abort_episode).
    ///
    /// The exploration noise of episode k is stream k of the seed, so a retried
    /// episode explores exactly as its aborted attempt did, and a run with an
    /// abort learns what the same run without one learns.
    pub fn begin_episode(&mut self, episode: u32) {
        let st = &mut self.state;
        self.rng = ChaCha8Rng::seed_from_u64(st.seed);
        self.rng.set_stream(u64::from(episode));
        st.cpg = self.cpg.start_state();
        let u_posture = self.actor.sample_posture(&st.theta, &mut self.rng);
        let mut phi = [0.0; N_POLICY];
        self.actor.add_grad_log_pi_posture(&st.theta, &u_posture, &mut phi);
        st.episode = Some(EpisodeRun {
            index: episode,
            step: 0,
            u_posture,
            phi,
            ret: 0.0,
            discount: 1.0,
            rewards: 0,
            last_hip_pitch: st.cfg.cpg.stand.hip_pitch,
            planned_steps: None,
        });
    }

    /// One control step: sensor neurons → actor (U = θX + δ) → CPG integrated over the
    /// control period → joint targets. Outside an episode the actor emits its mean
    /// (no exploration, nothing recorded).
    pub fn on_sensors(&mut self, s: &SensorInput) -> (Command, CpgSnapshot) {
        let st = &mut self.state;
        let x = feedback(&st.cfg.cpg.stand, s);
        let (u, u_posture, episode, step) = match &mut st.episode {
            Some(ep) => {
                let u = self.actor.sample_feedback(&st.theta, &x, &mut self.rng);
                self.actor.add_grad_log_pi_feedback(&st.theta, &x, &u, &mut ep.phi);
                ep.last_hip_pitch = s.hip_pitch[0];
                ep.step += 1;
                (u, ep.u_posture, ep.index, ep.step - 1)
            }
            None => (
                Actor::mean_feedback(&st.theta, &x),
                Actor::mean_posture(&st.theta),
                0,
                0,
            ),
        };
        self.cpg.advance(&mut st.cpg, &u);
        let tau = Cpg::tau(&st.cpg);
        let offsets = self.cpg.offsets(&tau, &u_posture, s);
        let p = &st.cfg.cpg.stand;
        let mut positions = [0.0; 12];
        for leg in 0..2 {
            let o = &offsets[5 * leg..5 * leg + 5];
            positions[6 * leg..6 * leg + 6].copy_from_slice(&[
                p.hip_yaw_pitch,
                p.hip_roll + o[3],
                p.hip_pitch + o[0],
                p.knee_pitch + o[1],
                p.ankle_pitch + o[2],
                p.ankle_roll + o[4],
            ]);
        }
        let snapshot = CpgSnapshot {
            episode,
            step,
            z: st.cpg.hopf.z,
            s: st.cpg.hopf.s,
            y: st.cpg.y,
            tau,
            x,
            u,
            u_posture,
            offsets,
        };
        (
            Command {
                names: &JOINT_NAMES,
                positions,
            },
            snapshot,
        )
    }

    /// The immediate reward r of the latest step (Eq. 30); ignored outside an episode.
    pub fn on_reward(&mut self, r: f64) {
        let gamma = self.state.cfg.learning.gamma;
        if let Some(ep) = &mut self.state.episode {
            ep.ret += ep.discount * r;
            ep.discount *= gamma;
            ep.rewards += 1;
        }
    }

    /// Drops the open episode: nothing of it enters the statistics or the GAR.
    pub fn abort_episode(&mut self) {
        self.state.episode = None;
    }

    /// Sets the open episode's planned length in control steps (the
    /// supervisor's `max_steps`), which `ArHorizon::Planned` averages over.
    pub fn plan_episode_length(&mut self, steps: u32) {
        if let Some(ep) = self.state.episode.as_mut() {
            ep.planned_steps = (steps > 0).then_some(steps);
        }
    }

    /// Ends the open episode and applies Schema 1 and the AR > GAR rule. The
    /// terminal basis is ψ = `terminal_basis_scale`·F with F the left hip pitch of the
    /// episode's last sample (the paper: "F is the joint value of hip").
    pub fn end_episode(&mut self) -> PolicyDecision {
        let st = &mut self.state;
        let lc = &st.cfg.learning;
        let mut d = PolicyDecision {
            episode: 0,
            theta: st.theta,
            w: [0.0; N_THETA],
            delta: [0.0; N_THETA],
            ar: 0.0,
            gar: st.rule.gar(lc.gar_window),
            accepted: false,
            reason: Reason::NoEpisode,
            fisher_rank: 0,
            fisher_condition: 0.0,
            updates: st.rule.updates(),
            consecutive_failures: st.rule.consecutive_failures(),
            converged: st.rule.finish() == Some(Finish::Converged),
            episode_cap_reached: st.rule.finish() == Some(Finish::EpisodeCap),
        };
        let Some(ep) = st.episode.take() else { return d };
        d.episode = ep.index;
        if ep.rewards == 0 {
            d.reason = Reason::NoRewards;
            return d;
        }
        let horizon = match (lc.ar_horizon, ep.planned_steps) {
            (ArHorizon::Planned, Some(n)) => n.max(ep.rewards),
            _ => ep.rewards,
        };
        d.ar = ep.ret / horizon as f64;
        if st.rule.finish().is_some() {
            d.reason = Reason::Finished;
            return d;
        }
        let ret = match lc.return_kind {
            ReturnKind::Sum => ep.ret,
            ReturnKind::Mean => d.ar,
        };
        st.enac
            .add_episode(&ep.phi, &[lc.terminal_basis_scale * ep.last_hip_pitch], ret);
        let j = st.rule.judge(lc, d.ar, st.enac.episodes());
        d.ar = j.ar;
        d.gar = j.gar;
        d.reason = match j.gate {
            Gate::Evaluating => Reason::Evaluating,
            Gate::TooFewEpisodes => Reason::TooFewEpisodes,
            Gate::Passed => Reason::Accepted,
            Gate::Failed => Reason::ArNotAboveGar,
        };
        if j.gate != Gate::Evaluating {
            let ng = st.enac.solve(Ridge {
                diag: lc.ridge_diag,
                identity: lc.ridge_identity,
            });
            d.w.copy_from_slice(&ng.w);
            d.fisher_rank = ng.fisher_rank;
            d.fisher_condition = ng.fisher_condition;
            if j.gate == Gate::Passed {
                let step = lc.step.delta(&ng.w[..N_POLICY], &ng.fisher_bar, st.rule.step_scale(lc));
                d.delta[..N_POLICY].copy_from_slice(&step);
                // θ9 is the critic's weight: it takes the regression's estimate.
                d.delta[THETA9] = ng.w[THETA9] - st.theta[THETA9];
                for (t, dt) in st.theta.iter_mut().zip(&d.delta) {
                    *t += dt;
                }
                d.accepted = true;
            }
            st.enac.forget(lc.forgetting);
            tracing::debug!(
                episode = ep.index,
                reason = d.reason.as_str(),
                ar = d.ar,
                gar = ?d.gar,
                fisher_rank = d.fisher_rank,
                fisher_condition = d.fisher_condition,
                w = ?d.w,
                delta = ?d.delta,
                "eNAC evaluation"
            );
        }
        d.theta = st.theta;
        d.updates = st.rule.updates();
        d.consecutive_failures = st.rule.consecutive_failures();
        d.converged = st.rule.finish() == Some(Finish::Converged);
        d.episode_cap_reached = st.rule.finish() == Some(Finish::EpisodeCap);
        d
    }

    /// A learner with this one's configuration and seed at `theta`, nothing
    /// learned: an episode begun on it is answered as this learner answered
    /// that episode when its θ was `theta` (episode k's noise is stream k of
    /// the seed, the CPG starts from its start state). For re-running an
    /// episode already learned from.
    pub fn replica_at(&self, theta: Theta) -> Learner {
        let mut cfg = self.state.cfg.clone();
        cfg.actor.initial_theta = theta;
        Learner::new(cfg, self.state.seed).expect("a configuration in use is valid")
    }

    /// θ = [θ1..θ6, θp1, θp2, θ9].
    pub fn theta(&self) -> &Theta {
        &self.state.theta
    }

    /// The eNAC sufficient statistics.
    pub fn statistics(&self) -> &Enac {
        &self.state.enac
    }

    pub fn seed(&self) -> u64 {
        self.state.seed
    }

    /// Data of the driving node to be saved with the next [`save`](Self::save) (see
    /// `LearnerState::annex`); the learner itself never reads it.
    pub fn set_annex(&mut self, annex: serde_json::Value) {
        self.state.annex = Some(annex);
    }

    /// The node data of the last [`set_annex`](Self::set_annex) or of the checkpoint.
    pub fn annex(&self) -> Option<&serde_json::Value> {
        self.state.annex.as_ref()
    }

    /// Writes the whole state to `run_dir`'s checkpoint file (atomic, versioned,
    /// checksummed; see [`checkpoint`]).
    pub fn save(&self, run_dir: &Path) -> io::Result<()> {
        checkpoint::save(&self.state, run_dir)
    }

    /// Restores the learner saved in `run_dir`: `Ok(None)` when there is no
    /// checkpoint; an error when it is unreadable, corrupt, of another version, or
    /// was written with a configuration different from `cfg`.
    pub fn resume(run_dir: &Path, cfg: &LearnerConfig) -> Result<Option<Self>, CheckpointError> {
        cfg.validate().map_err(|e| CheckpointError::Config(e.0))?;
        Ok(checkpoint::load(run_dir, cfg)?.map(Self::from_state))
    }
}
