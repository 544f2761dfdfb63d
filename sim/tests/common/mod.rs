//! Shared by the integration tests: a default simulator and ground-plane coordinates.
#![allow(dead_code)] // each test binary uses its own subset

use toddler_sim::{NaoSim, SimConfig};

pub const G: f64 = 9.81;

pub fn sim() -> NaoSim {
    NaoSim::from_urdf_str(NaoSim::default_urdf(), SimConfig::default()).expect("default URDF builds")
}

/// Torso origin in the ground frame (x along the slope, y across), m.
pub fn torso_on_ground(sim: &NaoSim, slope: f64) -> [f64; 2] {
    let p = sim.sensors().truth.torso_position;
    [p[0] * slope.cos() + p[2] * slope.sin(), p[1]]
}

pub fn distance(a: [f64; 2], b: [f64; 2]) -> f64 {
    ((a[0] - b[0]).powi(2) + (a[1] - b[1]).powi(2)).sqrt()
}

/// Steps `seconds` of control periods.
pub fn run(sim: &mut NaoSim, seconds: f64) {
    for _ in 0..(seconds / sim.config().control_period).round() as usize {
        sim.step_control();
    }
}

pub fn upright(sim: &NaoSim) -> bool {
    let t = &sim.sensors().truth;
    t.tilt < 0.5 && t.torso_height > 0.25
}

/// Index of a joint in `joint_names` order.
pub fn joint(sim: &NaoSim, name: &str) -> usize {
    sim.joint_names().iter().position(|n| n == name).expect("known joint")
}

/// A walking-like scripted motion around StandInit (`stand` = StandInit targets), 1 Hz: lateral
/// weight shift (both hip rolls −0.12·sin, ankle rolls +0.12·sin) and, near each shift's peak,
/// lifting the unloaded foot (hip −l, knee +2l, ankle −l with l ≤ 0.2 rad) and dropping it
/// again: foot lift-off and impact every half cycle. Ramped in over 2 s.
pub fn stepping_targets(sim: &NaoSim, stand: &[f64], t: f64) -> Vec<f64> {
    let phase = (t * std::f64::consts::TAU).sin(); // + : weight on the left foot
    let ramp = (t / 2.0).min(1.0);
    let roll = 0.12 * phase * ramp;
    let lift = 0.2 * ramp * ((phase.abs() - 0.5).max(0.0) * 2.0);
    let swing = if phase > 0.0 { "R" } else { "L" };
    let mut q = stand.to_vec();
    for side in ["L", "R"] {
        q[joint(sim, &format!("{side}HipRoll"))] -= roll;
        q[joint(sim, &format!("{side}AnkleRoll"))] += roll;
    }
    q[joint(sim, &format!("{swing}HipPitch"))] -= lift;
    q[joint(sim, &format!("{swing}KneePitch"))] += 2.0 * lift;
    q[joint(sim, &format!("{swing}AnklePitch"))] -= lift;
    q
}
