//! Sensor-driven roll joints (Appendix A.2 "roll CPGs", SPEC 2.3 and 10.1): no
//! oscillator of their own, they follow the measured hip and ankle pitch.

use crate::config::{RollConfig, RollMode, StandPosture};
use crate::sensor_neuron::{SensorInput, sigmoid};

/// Roll offsets (rad) on StandInit: `hip[leg]`, `ankle[leg]`, 0 = left.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct RollOffsets {
    pub hip: [f64; 2],
    pub ankle: [f64; 2],
}

/// Appendix A.2: d_hip = sigmoid(P_sh,L, P_h,L, 28) − sigmoid(P_sh,R, P_h,R, 28) and
/// d_ankle = sigmoid(P_sa,L, P_a,L, 28) − sigmoid(P_sa,R, P_a,R, 28), then
/// - [`RollMode::Mirror`] (as printed): τ_hl = g_h d_hip, τ_hr = −τ_hl;
///   τ_al = g_a d_ankle, τ_ar = −τ_al;
/// - [`RollMode::Sway`] (measured): both hip rolls g_h d_hip, both ankle rolls g_a d_hip.
pub fn roll_offsets(cfg: &RollConfig, stand: &StandPosture, s: &SensorInput) -> RollOffsets {
    let diff = |threshold: f64, angle: [f64; 2]| {
        sigmoid(threshold, angle[0], cfg.sensitivity) - sigmoid(threshold, angle[1], cfg.sensitivity)
    };
    let d_hip = diff(stand.hip_pitch, s.hip_pitch);
    match cfg.mode {
        RollMode::Mirror => {
            let hip = cfg.hip_gain * d_hip;
            let ankle = cfg.ankle_gain * diff(stand.ankle_pitch, s.ankle_pitch);
            RollOffsets {
                hip: [hip, -hip],
                ankle: [ankle, -ankle],
            }
        }
        RollMode::Sway => {
            let hip = cfg.hip_gain * d_hip;
            let ankle = cfg.ankle_gain * d_hip;
            RollOffsets {
                hip: [hip, hip],
                ankle: [ankle, ankle],
            }
        }
    }
}
