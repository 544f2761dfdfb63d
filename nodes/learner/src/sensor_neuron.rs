//! Sensor neurons (paper Eq. 10, Appendix A.2, SPEC 2.3): proprioceptive (PP) hip,
//! anterior-extremity (AE) knee and exteroceptive (ET) ankle neurons, the states X_E,
//! X_F the actor multiplies by θ.

use crate::config::StandPosture;
use crate::motorneuron::N_NEURONS;

/// Sensitivity a of the hip PP neurons (0.5, Appendix A.2).
pub const HIP_SENSITIVITY: f64 = 0.5;
/// Sensitivity of the knee AE neuron (16: "a quick reflex at the extremity").
pub const KNEE_SENSITIVITY: f64 = 16.0;
/// Sensitivity of the ankle ET neurons (8).
pub const ANKLE_SENSITIVITY: f64 = 8.0;

/// One sensor sample, as the learner needs it. Index 0 = left leg, 1 = right leg.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct SensorInput {
    /// Measured pitch angles (rad, URDF +y axes: hip + = thigh backward, knee + = flex,
    /// ankle + = toes down).
    pub hip_pitch: [f64; 2],
    pub knee_pitch: [f64; 2],
    pub ankle_pitch: [f64; 2],
    /// Torso inclination P_g (rad), + = leaning forward (NAO AngleY).
    pub torso_pitch: f64,
    /// Ξ: the foot touches the ground (foot pressure sensors).
    pub contact: [bool; 2],
}

/// Eq. 10: sigmoid(θ_threshold, θ_input, a) = 1 / (1 + e^(a (θ_threshold − θ_input))).
#[inline]
pub fn sigmoid(threshold: f64, input: f64, a: f64) -> f64 {
    1.0 / (1.0 + (a * (threshold - input)).exp())
}

/// Appendix A.2, per leg in motorneuron order (hip E, hip F, knee E, knee F, ankle E,
/// ankle F; left then right):
/// - X_E1 = sigmoid(P_sh, P_h, −0.5), X_F1 = sigmoid(P_sh, P_h, 0.5);
/// - X_E2 = X_F2 = sigmoid(P_sk, P_k, 16) (the paper gives the same expression);
/// - X_E3 = Ξ·sigmoid(0, P_g, −8), X_F3 = Ξ·sigmoid(0, P_g, 8).
pub fn feedback(stand: &StandPosture, s: &SensorInput) -> [f64; N_NEURONS] {
    let mut x = [0.0; N_NEURONS];
    for leg in 0..2 {
        let o = 6 * leg;
        x[o] = sigmoid(stand.hip_pitch, s.hip_pitch[leg], -HIP_SENSITIVITY);
        x[o + 1] = sigmoid(stand.hip_pitch, s.hip_pitch[leg], HIP_SENSITIVITY);
        let knee = sigmoid(stand.knee_pitch, s.knee_pitch[leg], KNEE_SENSITIVITY);
        x[o + 2] = knee;
        x[o + 3] = knee;
        if s.contact[leg] {
            x[o + 4] = sigmoid(0.0, s.torso_pitch, -ANKLE_SENSITIVITY);
            x[o + 5] = sigmoid(0.0, s.torso_pitch, ANKLE_SENSITIVITY);
        }
    }
    x
}
