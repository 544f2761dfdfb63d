//! The layered CPG (paper Section 2.1, Fig. 1): Hopf rhythm/pattern layer →
//! motorneurons → joint position offsets around StandInit (Eq. 9), plus the
//! sensor-driven roll joints.

use serde::{Deserialize, Serialize};

use crate::config::{CpgConfig, Directions, KneeChannel};
use crate::hopf::{Hopf, HopfState};
use crate::motorneuron::{Motorneurons, N_NEURONS, activation};
use crate::roll::roll_offsets;
use crate::sensor_neuron::SensorInput;

/// Offsets per leg: hip pitch, knee pitch, ankle pitch, hip roll, ankle roll; left
/// then right (as in `CpgState.msg`).
pub const N_OFFSETS: usize = 10;

/// Dynamic state of the CPG: the four cells and the twelve motorneuron states y.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct CpgState {
    pub hopf: HopfState,
    pub y: [f64; N_NEURONS],
}

/// The fixed network.
#[derive(Clone, Debug)]
pub struct Cpg {
    pub hopf: Hopf,
    neurons: Motorneurons,
    dt: f64,
    substeps: usize,
    cfg: CpgConfig,
}

impl Cpg {
    pub fn new(cfg: &CpgConfig) -> Self {
        Self {
            hopf: Hopf::new(&cfg.hopf),
            neurons: Motorneurons::new(cfg.motorneuron_rate, cfg.dt),
            dt: cfg.dt,
            substeps: cfg.substeps(),
            cfg: cfg.clone(),
        }
    }

    /// Episode start: the cells on their limit cycle, the motorneurons at rest (y = 0,
    /// so every pitch offset starts at 0 and the robot leaves StandInit smoothly).
    pub fn start_state(&self) -> CpgState {
        CpgState {
            hopf: self.hopf.start_state(),
            y: [0.0; N_NEURONS],
        }
    }

    /// Integrates one control period with the actor's outputs `u` held (fixed step:
    /// RK4 for the cells, exact for the motorneurons).
    pub fn advance(&self, state: &mut CpgState, u: &[f64; N_NEURONS]) {
        for _ in 0..self.substeps {
            self.neurons.step(&mut state.y, &state.hopf.z, u);
            self.hopf.step(&mut state.hopf, self.dt);
        }
    }

    /// τ_E, τ_F = G(y) of every motorneuron (Eq. 5–6).
    pub fn tau(state: &CpgState) -> [f64; N_NEURONS] {
        state.y.map(activation)
    }

    /// Eq. 9, τ_i = T_E τ_Ei + T_F τ_Fi + W_pi X_pi, with T_E, T_F = ±T as the chosen
    /// [`Directions`] say, the chosen [`KneeChannel`], and the posture terms
    /// U_p1 (knee) and U_p2 (ankle); then the roll joints from the measured pitch.
    pub fn offsets(&self, tau: &[f64; N_NEURONS], u_posture: &[f64; 2], s: &SensorInput) -> [f64; N_OFFSETS] {
        let t = self.cfg.output_strength;
        // d = +1: τ = T(τE − τF) (A.2); d = −1: τ = T(τF − τE) (A.1).
        let d = match self.cfg.directions {
            Directions::PaperA2 => 1.0,
            Directions::AppendixA1 => -1.0,
        };
        let roll = roll_offsets(&self.cfg.roll, &self.cfg.stand, s);
        let mut out = [0.0; N_OFFSETS];
        for leg in 0..2 {
            let n = &tau[6 * leg..6 * leg + 6];
            let (hip_e, hip_f, knee_e, knee_f, ankle_e, ankle_f) = (n[0], n[1], n[2], n[3], n[4], n[5]);
            let knee = match self.cfg.knee {
                KneeChannel::PaperSum => t * (knee_e + knee_f),
                // The swing neuron is the kind whose hip term d·T(τE − τF) is negative
                // (thigh forward): τ_swing − τ_stance = −d (τE2 − τF2).
                KneeChannel::SwingHalf { gain } => gain * (-d * (knee_e - knee_f)).max(0.0),
            };
            let o = &mut out[5 * leg..5 * leg + 5];
            o[0] = d * t * (hip_e - hip_f);
            o[1] = knee + u_posture[0];
            o[2] = d * t * (ankle_e - ankle_f) + u_posture[1];
            o[3] = roll.hip[leg];
            o[4] = roll.ankle[leg];
        }
        out
    }
}
