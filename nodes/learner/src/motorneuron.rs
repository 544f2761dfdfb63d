//! Motorneuron layer (paper Eq. 5–8, SPEC 2.2): an extensor and a flexor neuron for
//! hip, knee and ankle pitch of each leg, fed by the Hopf cells and the actor.
//!
//! Neuron order (as in `CpgState.msg`): per leg hip E, hip F, knee E, knee F, ankle E,
//! ankle F; left leg (0..6) then right leg (6..12).

use crate::hopf::{LEFT_EXTENSOR, LEFT_FLEXOR, RIGHT_EXTENSOR, RIGHT_FLEXOR};

pub const N_NEURONS: usize = 12;

/// The Hopf cell j with V_kj = 1 for motorneuron k (all other V_kj = 0, Eq. 7–8): every
/// extensor neuron of a leg is driven by that leg's extensor cell, every flexor neuron
/// by its flexor cell. (The paper fixes V ∈ {−1, +1} without listing it; +1 from the
/// cell of the same name and leg is the reading under which SPEC 10.1's gait steps.)
pub const DRIVER: [usize; N_NEURONS] = [
    LEFT_EXTENSOR,
    LEFT_FLEXOR,
    LEFT_EXTENSOR,
    LEFT_FLEXOR,
    LEFT_EXTENSOR,
    LEFT_FLEXOR,
    RIGHT_EXTENSOR,
    RIGHT_FLEXOR,
    RIGHT_EXTENSOR,
    RIGHT_FLEXOR,
    RIGHT_EXTENSOR,
    RIGHT_FLEXOR,
];

/// Eq. 7–8: I_k = Σ_j V_kj z_j + Σ W_k X_k, where the actor's output U_k = W_k X_k
/// (+ exploration) is the second sum (Eq. 11–14).
#[inline]
pub fn input(z: &[f64; 4], u: &[f64; N_NEURONS], k: usize) -> f64 {
    z[DRIVER[k]] + u[k]
}

/// G of Eq. 5–6: the logistic sigmoid τ = 1 / (1 + e^(−y)).
#[inline]
pub fn activation(y: f64) -> f64 {
    1.0 / (1.0 + (-y).exp())
}

/// The twelve neurons' fixed dynamics.
#[derive(Clone, Debug)]
pub struct Motorneurons {
    /// e^(−dt/ς) for the integration step dt.
    decay: f64,
}

impl Motorneurons {
    /// `rate` = 1/ς in s⁻¹ (see `CpgConfig::motorneuron_rate`), `dt` the step.
    pub fn new(rate: f64, dt: f64) -> Self {
        Self {
            decay: (-rate * dt).exp(),
        }
    }

    /// Eq. 5–6: ς dy/dt = −y + I, solved exactly over one step with I held at its
    /// value at the start of the step: y ← I + (y − I) e^(−dt/ς).
    #[inline]
    pub fn step(&self, y: &mut [f64; N_NEURONS], z: &[f64; 4], u: &[f64; N_NEURONS]) {
        for (k, yk) in y.iter_mut().enumerate() {
            let i = input(z, u, k);
            *yk = i + (*yk - i) * self.decay;
        }
    }
}
