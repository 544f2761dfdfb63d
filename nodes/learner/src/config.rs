//! Every parameter of the learner, with its default and the reason for it.
//!
//! Two presets:
//! - [`LearnerConfig::default`]: the measured stepping configuration "G" (SPEC 10.1)
//!   plus the learning recipe of SPEC 10.3 (normalised natural step ε = 0.5, GAR over
//!   the last 10 evaluations). This is what the robot runs.
//! - [`LearnerConfig::paper`]: the forms exactly as printed in Li, Lowe & Ziemke (2013)
//!   (Eq. 3 as printed, A.2 output signs, knee τE + τF, mirrored roll, θ ← θ + 0.01·w,
//!   GAR over all history). The paper does not give ω_down, T or a roll gain; those free
//!   numbers keep the values of the default.
//!
//! All types are serde structs with `#[serde(default)]`, so a node can fill any subset
//! from ROS parameters or a YAML/JSON file and get the default for the rest; unknown
//! keys are rejected so a typo does not silently fall back to a default.

use serde::{Deserialize, Serialize};

use crate::actor::N_THETA;

/// The standing posture (NAOqi "StandInit", rad) the CPG offsets are added to, and
/// the thresholds P_s· of the sensor neurons (Appendix A).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct StandPosture {
    pub hip_yaw_pitch: f64,
    pub hip_roll: f64,
    pub hip_pitch: f64,
    pub knee_pitch: f64,
    pub ankle_pitch: f64,
    pub ankle_roll: f64,
}

impl Default for StandPosture {
    /// NAOqi StandInit leg angles (both legs), as in `nao_model.md`.
    fn default() -> Self {
        Self {
            hip_yaw_pitch: 0.0,
            hip_roll: 0.0,
            hip_pitch: -0.45,
            knee_pitch: 0.70,
            ankle_pitch: -0.35,
            ankle_roll: 0.0,
        }
    }
}

/// Which half of the Hopf cycle uses ω_up (Eq. 3). SPEC 10 item 4.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum FastHalf {
    /// Eq. 3 as printed: ω_up while s > 0, which is when z *falls*; z rises during
    /// 5/6 of the cycle, the reverse of the paper's text.
    Printed,
    /// The paper's text ("increases 5 times faster than decreases"): the sign inside
    /// the sigmoids is flipped so ω_up acts while s < 0, when z rises.
    Text,
}

/// Hopf rhythm/pattern layer (Eq. 1–3).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct HopfConfig {
    /// Convergence rate a = 5 (paper).
    pub a: f64,
    /// Squared amplitude m = 1 (paper).
    pub m: f64,
    /// ω_down in Hz (Eq. 3 supplies the 2π). Not given by the paper. 1.2 Hz gives a
    /// 0.5 s CPG period (one step every 0.25 s): the straightest and most robust value
    /// of the measured grid (SPEC 10.1; 0.8 Hz turned, 1.0 Hz needed a larger knee gain).
    pub omega_down_hz: f64,
    /// ω_up / ω_down = 5 (paper, from children's gait data).
    pub up_down_ratio: f64,
    /// Which half is fast. Default: the text (z rises fast). The measured gait did not
    /// depend on it (1.058 vs 1.033 m, SPEC 10.1), so the text's meaning wins.
    pub fast_half: FastHalf,
    /// Steepness of the sigmoids that switch between ω_up and ω_down (100, paper).
    pub switch_gain: f64,
}

impl Default for HopfConfig {
    fn default() -> Self {
        Self {
            a: 5.0,
            m: 1.0,
            omega_down_hz: 1.2,
            up_down_ratio: 5.0,
            fast_half: FastHalf::Text,
            switch_gain: 100.0,
        }
    }
}

/// Flexor/extensor sign convention of the hip and ankle outputs (SPEC 10 item 3).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Directions {
    /// Appendix A.2 output formulas: hip τ = T(τE − τF), ankle τ = T(τE − τF) + U_p2.
    PaperA2,
    /// Appendix A.1 directions (flexor "+", extensor "−"): hip τ = T(τF − τE), ankle
    /// τ = T(τF − τE) + U_p2. The only reading under which the ankle reflex
    /// (θ5 = θ6 = 3) corrects a forward lean.
    AppendixA1,
}

/// The knee's CPG channel (SPEC 10 item 1).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum KneeChannel {
    /// Appendix A.2 as printed: τ₂ = T(τE2 + τF2) + U_p1. The anti-phase neurons cancel
    /// (G(y) + G(−y) = 1): the knee gets a constant and no rhythm.
    PaperSum,
    /// Our departure: τ₂ = gain·max(0, τ_swing − τ_stance) + U_p1, where τ_swing is the
    /// knee motorneuron of the kind (E or F) whose hip output moves the thigh forward
    /// under the chosen [`Directions`]. The knee flexes only in swing; the stance knee
    /// stays at StandInit. Measured: the only knee reading that steps forward.
    SwingHalf {
        /// Tk in rad per unit of G. 0.5 measured (0.4–0.7 all pass, SPEC 10.1).
        gain: f64,
    },
}

/// How the roll joints follow the pitch joints (Appendix A roll CPGs, SPEC 10 item 2).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum RollMode {
    /// As printed: hip roll L = g_h·d_hip, R = −g_h·d_hip; ankle roll L = g_a·d_ankle,
    /// R = −g_a·d_ankle, with d_· the left-minus-right sigmoid(28) difference of that
    /// pitch joint. In NAO joint coordinates both legs spread or close together and the
    /// robot turns (measured yaw 0.6–1.25 rad in 30 s).
    Mirror,
    /// Measured lateral sway: both hip rolls = g_h·d_hip and both ankle rolls =
    /// g_a·d_hip (the hip difference drives both, so with g_a = −g_h the soles stay
    /// parallel to the ground). With g_h < 0 the pelvis moves over the stance foot.
    Sway,
}

/// Sensor-driven roll joints.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct RollConfig {
    pub mode: RollMode,
    /// g_h, rad per unit of the sigmoid difference. −0.25: shifts the pelvis over the
    /// stance foot and unloads the swing foot (≥ 0.1 rad needed; +0.25 walks backward).
    pub hip_gain: f64,
    /// g_a, rad per unit. +0.25 = −g_h keeps the soles flat in sway mode.
    pub ankle_gain: f64,
    /// Sensitivity of the roll sensor neurons (28, paper).
    pub sensitivity: f64,
}

impl Default for RollConfig {
    fn default() -> Self {
        Self {
            mode: RollMode::Sway,
            hip_gain: -0.25,
            ankle_gain: 0.25,
            sensitivity: 28.0,
        }
    }
}

/// The layered CPG below the actor: motorneurons (Eq. 5–9) and output combination.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct CpgConfig {
    pub hopf: HopfConfig,
    /// Motorneuron rate 1/ς in s⁻¹. The paper's "damping constant ς = 10" read as a
    /// rate of 10 s⁻¹ (time constant 0.1 s): a 10 s time constant would erase a ~1 Hz
    /// rhythm (SPEC 2.2).
    pub motorneuron_rate: f64,
    /// T = T_E = T_F (Eq. 9), rad of joint offset per unit of G. Not given by the
    /// paper. 0.3 measured: 0.2 steps but covers ≤ 0.3 m, 0.4 fell in 14 of 24 runs.
    pub output_strength: f64,
    pub directions: Directions,
    pub knee: KneeChannel,
    pub roll: RollConfig,
    pub stand: StandPosture,
    /// Fixed integration step of the Hopf cells and motorneurons (s). 1 ms RK4:
    /// SPEC 2.1 asks for ≤ 1 ms; the ω switch (sigmoid gain 100) spans ~2 ms.
    pub dt: f64,
    /// Control period (s): one sensor sample in, one command out. 10 ms = NAOqi's DCM
    /// cycle; the paper's "every 1.5 ms" is its simulator's step (SPEC 6).
    pub control_period: f64,
}

impl CpgConfig {
    /// Number of CPG sub-steps per control period.
    pub fn substeps(&self) -> usize {
        (self.control_period / self.dt).round() as usize
    }
}

impl Default for CpgConfig {
    fn default() -> Self {
        Self {
            hopf: HopfConfig::default(),
            motorneuron_rate: 10.0,
            output_strength: 0.3,
            directions: Directions::AppendixA1,
            knee: KneeChannel::SwingHalf { gain: 0.5 },
            roll: RollConfig::default(),
            stand: StandPosture::default(),
            dt: 0.001,
            control_period: 0.01,
        }
    }
}

/// The Gaussian actor (Section 3.1.1, Appendix A.2).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct ActorConfig {
    /// σ of the six feedback terms U_E1, U_F1, U_E2, U_F2, U_E3, U_F3, drawn every
    /// control step. 0.02 (paper: below 0.01 learning stalls, above 0.1 it is noise).
    pub sigma_feedback: [f64; 6],
    /// σ of the posture terms U_p1, U_p2, drawn once per episode. 0.05 (paper).
    pub sigma_posture: [f64; 2],
    /// Initial θ = [θ1..θ6, θp1, θp2, θ9] = 0 except θ5 = θ6 = 3 (paper).
    pub initial_theta: [f64; N_THETA],
}

impl Default for ActorConfig {
    fn default() -> Self {
        Self {
            sigma_feedback: [0.02; 6],
            sigma_posture: [0.05; 2],
            initial_theta: [0.0, 0.0, 0.0, 0.0, 3.0, 3.0, 0.0, 0.0, 0.0],
        }
    }
}

/// What the regression target R of an episode is.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum ReturnKind {
    /// R = Σ_l γ^l r_l (Schema 1's "general reward"). ≈ 14 000 for a 30 s episode.
    Sum,
    /// R = (1/H) Σ_l γ^l r_l (Eq. 29's form; equals AR).
    Mean,
}

/// How θ moves along the natural gradient w once an update is accepted.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum StepRule {
    /// θ ← θ + α·w (Eq. 25; α = 0.01 in the paper). Tied to the return's scale:
    /// measured first steps of 0.23–0.76 rad that topple the robot.
    Alpha { alpha: f64 },
    /// θ ← θ + ε·w/√(wᵀF̄w), F̄ = ridged Fisher / M (Peters & Schaal's normalised
    /// step; KL per update ≈ ε²/2). Invariant to the reward's scale.
    Normalised { epsilon: f64 },
    /// θ ← θ + clip(α·w, ±cap) per component.
    Capped { alpha: f64, cap: f64 },
}

/// The denominator of AR.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum ArHorizon {
    /// Mean over the steps the episode lasted (the paper's "average reward").
    /// Measured flaw: an episode that ends in a forward fall after 0.3 s averages
    /// ~4.5 (upright start, r_distance of the lunge) against ~3.4 for 30 s of
    /// walking, and the update rule climbs towards such falls (with a constant
    /// step, seed 3 fell within 0.36 s in its last 60 of 100 episodes;
    /// docs/results/learning.md).
    Lasted,
    /// Summed reward over the planned episode length (the supervisor's
    /// `max_steps`, from the START event): the steps a fall loses count as 0, so
    /// falling early costs what it should. Equals `Lasted` when nothing falls.
    Planned,
}

/// What a change of slope between episodes does to the update rule.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum SlopeChange {
    /// A new task: the failure streak, convergence, the GAR history, the episode
    /// cap and the step decay start again; θ and the eNAC statistics carry over
    /// (the paper: the critical slope's update direction "has been found by the
    /// learning process of previous slope walking"). Each slope of experiment 2
    /// then learns until it converges, which its 80 "converged walking gaits"
    /// (10 runs × 8 slopes) need.
    NewTask,
    /// One task for the whole run: once converged, θ stays frozen on every later
    /// slope.
    Continue,
}

/// Critic (eNAC, Schema 1) and the update rule.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct LearningConfig {
    /// Discount γ (the paper's α_l in Schema 1; not given). 1: episodes are finite
    /// (≤ 30 s) and Eq. 30 pays every step equally; AR is then the mean reward.
    pub gamma: f64,
    /// Sum (Schema 1, SPEC 10.3's recipe) or mean (Eq. 29).
    pub return_kind: ReturnKind,
    /// What AR (the average reward of the AR > GAR rule) averages over.
    pub ar_horizon: ArHorizon,
    /// Scale of the terminal-state basis ψ = scale·F_end (F_end = left hip pitch of
    /// the episode's last sample, rad), whose weight is θ9. 0.1 (Appendix A.2).
    pub terminal_basis_scale: f64,
    /// Ridge on the Fisher before inversion: F + ridge_diag·diag(F) + ridge_identity·I,
    /// then an SVD pseudo-inverse. 1e-3·diag keeps the step scale-invariant (it scales
    /// with F); 1e-9·I only guards exact zeros (measured recipe, SPEC 10.2).
    pub ridge_diag: f64,
    pub ridge_identity: f64,
    /// Statistics × λ before each new evaluation is added. 1 = all history (paper).
    pub forgetting: f64,
    /// No update before this many episodes are in the statistics. The regression has
    /// N_THETA + 1 unknowns (8 policy weights, θ9, baseline), so fewer than 10
    /// episodes cannot determine it: the pseudo-inverse then gives its
    /// minimum-norm solution. 10; the paper sets no minimum (1).
    pub min_episodes: u32,
    pub step: StepRule,
    /// Step × 1/(1 + updates/k) when `Some(k)`, None = constant. Some(5): with a
    /// constant step the posture random-walks into falling on flat ground (late
    /// falls 14 / 38 / 13 of 40 for seeds 1–3, 100 episodes); k = 5 gave 3 / 0 / 11
    /// (docs/results/learning.md). SPEC 10.3 saw it stall an uphill task halfway:
    /// set 0 (constant) there. The paper preset keeps a constant step.
    pub step_decay: Option<f64>,
    /// GAR over the last N evaluations (`Some(N)`) or over all history (`None`, paper).
    /// Some(10): the best single addition measured; an all-history GAR froze θ for good
    /// after one bad update (SPEC 10.2/10.3).
    pub gar_window: Option<u32>,
    /// Episodes per evaluated θ; the AR > GAR test uses their mean AR. 1 (paper).
    pub episodes_per_evaluation: u32,
    /// Converged after K consecutive evaluations that fail AR > GAR. 20: with a window
    /// of 10 and ±0.3 AR noise, 20 failures in a row means no direction helps any more.
    pub max_consecutive_failures: u32,
    /// Hard cap on episodes per task; learning stops (θ frozen) when reached. 300 (the
    /// paper converged within ~80 updating episodes; the spikes used 60).
    pub max_episodes: u32,
    /// What a new slope does (the paper does not say; see [`SlopeChange`]).
    pub slope_change: SlopeChange,
}

impl Default for LearningConfig {
    fn default() -> Self {
        Self {
            gamma: 1.0,
            return_kind: ReturnKind::Sum,
            ar_horizon: ArHorizon::Planned,
            terminal_basis_scale: 0.1,
            ridge_diag: 1e-3,
            ridge_identity: 1e-9,
            forgetting: 1.0,
            min_episodes: (N_THETA + 1) as u32,
            step: StepRule::Normalised { epsilon: 0.5 },
            step_decay: Some(5.0),
            gar_window: Some(10),
            episodes_per_evaluation: 1,
            max_consecutive_failures: 20,
            max_episodes: 300,
            slope_change: SlopeChange::NewTask,
        }
    }
}

/// The whole learner's parameters.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct LearnerConfig {
    pub cpg: CpgConfig,
    pub actor: ActorConfig,
    pub learning: LearningConfig,
}

/// A parameter combination the learner cannot run with.
#[derive(Debug, thiserror::Error, PartialEq)]
#[error("invalid learner configuration: {0}")]
pub struct ConfigError(pub String);

impl LearnerConfig {
    /// The paper's printed forms (see the module doc).
    pub fn paper() -> Self {
        let mut c = Self::default();
        c.cpg.hopf.fast_half = FastHalf::Printed;
        c.cpg.directions = Directions::PaperA2;
        c.cpg.knee = KneeChannel::PaperSum;
        // The paper gives no roll gain; the printed sign (+ on the left) at the
        // measured magnitude.
        c.cpg.roll = RollConfig {
            mode: RollMode::Mirror,
            hip_gain: 0.25,
            ankle_gain: 0.25,
            sensitivity: 28.0,
        };
        c.learning.step = StepRule::Alpha { alpha: 0.01 };
        c.learning.gar_window = None;
        c.learning.ar_horizon = ArHorizon::Lasted;
        c.learning.step_decay = None;
        c
    }

    /// Checks every constraint the code relies on.
    pub fn validate(&self) -> Result<(), ConfigError> {
        let err = |m: String| Err(ConfigError(m));
        let c = &self.cpg;
        if !(c.dt > 0.0 && c.dt <= 0.001 + 1e-12) {
            return err(format!("cpg.dt = {} s: must be in (0, 1 ms]", c.dt));
        }
        let n = c.control_period / c.dt;
        if n < 1.0 || (n - n.round()).abs() > 1e-9 {
            return err(format!(
                "cpg.control_period = {} s must be a whole multiple of cpg.dt = {} s",
                c.control_period, c.dt
            ));
        }
        if c.motorneuron_rate <= 0.0 || c.hopf.a <= 0.0 || c.hopf.m <= 0.0 || c.hopf.omega_down_hz <= 0.0 {
            return err("hopf.a, hopf.m, hopf.omega_down_hz and motorneuron_rate must be > 0".into());
        }
        let a = &self.actor;
        if a.sigma_feedback
            .iter()
            .chain(&a.sigma_posture)
            .any(|s| s.is_nan() || *s < 0.0)
        {
            return err("exploration σ must be ≥ 0".into());
        }
        let l = &self.learning;
        if !(l.gamma > 0.0 && l.gamma <= 1.0) {
            return err(format!("learning.gamma = {}: must be in (0, 1]", l.gamma));
        }
        if !(0.0..=1.0).contains(&l.forgetting) {
            return err(format!("learning.forgetting = {}: must be in [0, 1]", l.forgetting));
        }
        if l.min_episodes == 0 {
            return err("learning.min_episodes must be ≥ 1".into());
        }
        if l.episodes_per_evaluation == 0 || l.max_consecutive_failures == 0 {
            return err("learning.episodes_per_evaluation and max_consecutive_failures must be ≥ 1".into());
        }
        if l.gar_window == Some(0) {
            return err("learning.gar_window must be ≥ 1 (or null for all history)".into());
        }
        if matches!(l.step_decay, Some(k) if k.is_nan() || k <= 0.0) {
            return err("learning.step_decay must be > 0 (or null for a constant step)".into());
        }
        if l.ridge_diag < 0.0 || l.ridge_identity < 0.0 {
            return err("learning.ridge_* must be ≥ 0".into());
        }
        Ok(())
    }
}
