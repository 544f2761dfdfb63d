//! Sensor neurons, motorneurons, the Eq. 9 output combination and the roll joints
//! at known inputs, against values computed by hand from the SPEC 2.2–2.3 formulas.

use toddler_learner::config::{CpgConfig, Directions, KneeChannel, RollConfig, RollMode, StandPosture};
use toddler_learner::cpg::Cpg;
use toddler_learner::motorneuron::{Motorneurons, activation, input};
use toddler_learner::roll::roll_offsets;
use toddler_learner::sensor_neuron::{SensorInput, feedback, sigmoid};

fn close(a: f64, b: f64) {
    assert!((a - b).abs() < 1e-12, "{a} != {b}");
}

#[test]
fn eq10_sigmoid() {
    // 1 / (1 + e^(0.5 (−0.45 − (−0.35)))) = 1 / (1 + e^(−0.05))
    close(sigmoid(-0.45, -0.35, 0.5), 0.5124973964842103);
    close(sigmoid(0.3, 0.3, 16.0), 0.5);
}

#[test]
fn appendix_a_sensor_neurons() {
    let s = SensorInput {
        hip_pitch: [-0.35, -0.55],
        knee_pitch: [0.80, 0.70],
        ankle_pitch: [-0.35, -0.35],
        torso_pitch: 0.05,
        contact: [true, false],
    };
    let x = feedback(&StandPosture::default(), &s);
    // Left: hip 0.1 behind StandInit, knee 0.1 more flexed, foot on the ground.
    close(x[0], 0.4875026035157896); // X_E1 = 1/(1 + e^(−0.5·(−0.1))) = 1/(1 + e^0.05)
    close(x[1], 0.5124973964842103); // X_F1 = 1/(1 + e^(−0.05))
    close(x[2], 0.8320183851339245); // X_E2 = 1/(1 + e^(16·(−0.1)))
    close(x[3], 0.8320183851339245); // X_F2, the same expression
    close(x[4], 0.401312339887548); // X_E3 = Ξ/(1 + e^(−8·(−0.05))) = 1/(1 + e^0.4)
    close(x[5], 0.598687660112452); // X_F3 = Ξ/(1 + e^(8·(−0.05)))
    // Right: hip 0.1 in front, knee at StandInit, foot in the air (Ξ = 0).
    close(x[6], 0.5124973964842103);
    close(x[7], 0.4875026035157896);
    close(x[8], 0.5);
    close(x[9], 0.5);
    close(x[10], 0.0);
    close(x[11], 0.0);
}

#[test]
fn motorneuron_relaxes_to_its_input_with_rate_10() {
    let n = Motorneurons::new(10.0, 0.001);
    let z = [0.0, 0.6, 0.0, 0.0]; // left extensor cell
    let mut u = [0.0; 12];
    u[0] = 0.4; // left hip E: I = 0.6 + 0.4 = 1
    close(input(&z, &u, 0), 1.0);
    close(input(&z, &u, 1), 0.0); // left hip F is driven by the left flexor cell
    let mut y = [0.0; 12];
    for _ in 0..100 {
        n.step(&mut y, &z, &u);
    }
    // y(0.1 s) = 1 − e^(−10·0.1)
    assert!((y[0] - 0.6321205588285577).abs() < 1e-12, "{}", y[0]);
    close(y[1], 0.0);
    close(y[2], 0.6 * 0.6321205588285577); // left knee E: same cell, no actor input
    close(activation(0.6321205588285577), 0.6529701368564691);
    close(activation(0.0), 0.5);
}

/// τ per leg: hip E, hip F, knee E, knee F, ankle E, ankle F.
const TAU: [f64; 12] = [0.7, 0.2, 0.8, 0.3, 0.4, 0.6, 0.2, 0.7, 0.3, 0.8, 0.6, 0.4];
const POSTURE: [f64; 2] = [0.05, -0.02];

fn pitch_offsets(directions: Directions, knee: KneeChannel) -> [f64; 6] {
    let cfg = CpgConfig {
        directions,
        knee,
        ..CpgConfig::default()
    };
    let s = SensorInput {
        hip_pitch: [-0.45; 2],
        knee_pitch: [0.7; 2],
        ankle_pitch: [-0.35; 2],
        ..Default::default()
    };
    let o = Cpg::new(&cfg).offsets(&TAU, &POSTURE, &s);
    assert_eq!([o[3], o[4], o[8], o[9]], [0.0; 4], "no roll at StandInit");
    [o[0], o[1], o[2], o[5], o[6], o[7]]
}

#[test]
fn eq9_outputs_appendix_a1_with_swing_knee() {
    // T = 0.3, Tk = 0.5. Left: hip T(τF − τE) = −0.15 (thigh forward = swing), knee
    // Tk·max(0, τE − τF) + U_p1 = 0.30, ankle T(τF − τE) + U_p2 = 0.04.
    // Right: hip +0.15 (stance), knee 0 + U_p1, ankle −0.08.
    let o = pitch_offsets(Directions::AppendixA1, KneeChannel::SwingHalf { gain: 0.5 });
    for (a, b) in o.iter().zip([-0.15, 0.30, 0.04, 0.15, 0.05, -0.08]) {
        close(*a, b);
    }
}

#[test]
fn eq9_outputs_paper_a2_with_knee_sum() {
    // Hip T(τE − τF), knee T(τE + τF) + U_p1, ankle T(τE − τF) + U_p2.
    let o = pitch_offsets(Directions::PaperA2, KneeChannel::PaperSum);
    for (a, b) in o.iter().zip([0.15, 0.38, -0.08, -0.15, 0.38, 0.04]) {
        close(*a, b);
    }
    // Under A.2 the thigh moves forward when τF > τE, so F is the swing neuron.
    let o = pitch_offsets(Directions::PaperA2, KneeChannel::SwingHalf { gain: 0.5 });
    close(o[1], 0.05);
    close(o[4], 0.30);
}

#[test]
fn roll_joints_mirror_and_sway() {
    let stand = StandPosture::default();
    let s = SensorInput {
        hip_pitch: [-0.40, -0.50],
        ankle_pitch: [-0.35, -0.30],
        ..Default::default()
    };
    // d_hip = 1/(1 + e^(28·(−0.05))) − 1/(1 + e^(28·0.05)); d_ankle = 0.5 − 1/(1 + e^(−1.4)).
    let (d_hip, d_ankle) = (0.6043677771171634, -0.3021838885585817);
    let mirror = RollConfig {
        mode: RollMode::Mirror,
        hip_gain: 0.25,
        ankle_gain: 0.1,
        sensitivity: 28.0,
    };
    let r = roll_offsets(&mirror, &stand, &s);
    close(r.hip[0], 0.25 * d_hip);
    close(r.hip[1], -0.25 * d_hip);
    close(r.ankle[0], 0.1 * d_ankle);
    close(r.ankle[1], -0.1 * d_ankle);
    let r = roll_offsets(&RollConfig::default(), &stand, &s);
    close(r.hip[0], -0.25 * d_hip);
    close(r.hip[1], -0.25 * d_hip);
    close(r.ankle[0], 0.25 * d_hip);
    close(r.ankle[1], 0.25 * d_hip);
}
