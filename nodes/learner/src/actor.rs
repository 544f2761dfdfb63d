//! The actor: a Gaussian policy over the CPG's control signals (paper Eq. 13–16,
//! Appendix A.2 Eq. A1–A4, Section 3.1.1).
//!
//! θ = [θ1 … θ6, θp1, θp2, θ9]. θ1…θ6 weight the sensor neurons of hip E/F, knee E/F,
//! ankle E/F (the same weights on both legs, by symmetry); θp1, θp2 are the knee and
//! ankle posture terms (X_p = 1); θ9 is the critic's terminal-state weight and not part
//! of the policy.

use rand::Rng;
use rand_distr::{Distribution, StandardNormal};

use crate::config::ActorConfig;
use crate::motorneuron::N_NEURONS;

/// θ1…θ6, θp1, θp2: the policy parameters.
pub const N_POLICY: usize = 8;
/// N_POLICY plus θ9.
pub const N_THETA: usize = 9;
/// Index of θp1 (θp2 follows).
pub const POSTURE: usize = 6;
/// Index of θ9.
pub const THETA9: usize = 8;

pub type Theta = [f64; N_THETA];

/// Exploration rates σ per term. A σ of 0 makes that term deterministic: U = θX
/// exactly, and it contributes nothing to ∇θ log π or to log π.
#[derive(Clone, Debug)]
pub struct Actor {
    sigma_feedback: [f64; 6],
    sigma_posture: [f64; 2],
}

impl Actor {
    pub fn new(cfg: &ActorConfig) -> Self {
        Self {
            sigma_feedback: cfg.sigma_feedback,
            sigma_posture: cfg.sigma_posture,
        }
    }

    /// Eq. A1–A3 (= Eq. 13–14): the mean Ū_k = θ_(k mod 6) X_k for the twelve
    /// motorneurons (order of `motorneuron`).
    pub fn mean_feedback(theta: &Theta, x: &[f64; N_NEURONS]) -> [f64; N_NEURONS] {
        std::array::from_fn(|k| theta[k % 6] * x[k])
    }

    /// Eq. A4 (= Eq. 15): Ū_p = θp X_p with X_p = (1, 1).
    pub fn mean_posture(theta: &Theta) -> [f64; 2] {
        [theta[POSTURE], theta[POSTURE + 1]]
    }

    /// Eq. 16, U ~ π(U | X) = N(θX, σ²) per component: the feedback terms, drawn every
    /// control step (left leg's six, then the right leg's).
    pub fn sample_feedback<R: Rng + ?Sized>(
        &self,
        theta: &Theta,
        x: &[f64; N_NEURONS],
        rng: &mut R,
    ) -> [f64; N_NEURONS] {
        let mean = Self::mean_feedback(theta, x);
        std::array::from_fn(|k| {
            let n: f64 = StandardNormal.sample(rng);
            mean[k] + self.sigma_feedback[k % 6] * n
        })
    }

    /// The posture terms, drawn once at the start of an episode.
    pub fn sample_posture<R: Rng + ?Sized>(&self, theta: &Theta, rng: &mut R) -> [f64; 2] {
        let mean = Self::mean_posture(theta);
        std::array::from_fn(|i| {
            let n: f64 = StandardNormal.sample(rng);
            mean[i] + self.sigma_posture[i] * n
        })
    }

    /// log π of one control step's feedback terms:
    /// Σ_k −(U_k − θX_k)² / (2σ²) − ln(σ √(2π)).
    pub fn log_pi_feedback(&self, theta: &Theta, x: &[f64; N_NEURONS], u: &[f64; N_NEURONS]) -> f64 {
        let mean = Self::mean_feedback(theta, x);
        (0..N_NEURONS)
            .map(|k| log_normal(u[k], mean[k], self.sigma_feedback[k % 6]))
            .sum()
    }

    /// log π of the episode's posture terms.
    pub fn log_pi_posture(&self, theta: &Theta, u: &[f64; 2]) -> f64 {
        let mean = Self::mean_posture(theta);
        (0..2).map(|i| log_normal(u[i], mean[i], self.sigma_posture[i])).sum()
    }

    /// Adds ∇θ log π of one step's feedback terms to `acc`:
    /// ∂/∂θ_j = Σ_(legs) (U − θ_j X) X / σ_j² (SPEC 3).
    pub fn add_grad_log_pi_feedback(
        &self,
        theta: &Theta,
        x: &[f64; N_NEURONS],
        u: &[f64; N_NEURONS],
        acc: &mut [f64; N_POLICY],
    ) {
        for k in 0..N_NEURONS {
            let j = k % 6;
            let s = self.sigma_feedback[j];
            if s > 0.0 {
                acc[j] += (u[k] - theta[j] * x[k]) * x[k] / (s * s);
            }
        }
    }

    /// Adds ∇θ log π of the posture terms to `acc`: ∂/∂θp_i = (U_p,i − θp_i) / σ_p,i².
    pub fn add_grad_log_pi_posture(&self, theta: &Theta, u: &[f64; 2], acc: &mut [f64; N_POLICY]) {
        for i in 0..2 {
            let s = self.sigma_posture[i];
            if s > 0.0 {
                acc[POSTURE + i] += (u[i] - theta[POSTURE + i]) / (s * s);
            }
        }
    }
}

/// ln N(u; μ, σ²); 0 for a deterministic term (σ = 0).
fn log_normal(u: f64, mean: f64, sigma: f64) -> f64 {
    if sigma > 0.0 {
        let e = (u - mean) / sigma;
        -0.5 * e * e - (sigma * (2.0 * std::f64::consts::PI).sqrt()).ln()
    } else {
        0.0
    }
}
