//! Issue 3: the same inputs give bit-identical sensor streams twice in a row, including after a
//! reset (and after a reset that follows a different episode).

mod common;
use common::*;
use toddler_sim::{NaoSim, Sensors};

/// 3 s of a swaying command pattern on the given slope; the whole sensor stream.
fn episode(sim: &mut NaoSim, slope: f64) -> Vec<Sensors> {
    sim.reset(slope, 0.8);
    let names = sim.joint_names().to_vec();
    let base = sim.targets().to_vec();
    let (hl, hr) = (joint(sim, "LHipRoll"), joint(sim, "RHipRoll"));
    let mut out = Vec::new();
    for k in 0..300 {
        let mut q = base.clone();
        let r = 0.1 * (k as f64 * 0.05).sin();
        q[hl] = r;
        q[hr] = r;
        sim.command(&names, &q).unwrap();
        sim.step_control();
        out.push(sim.sensors().clone());
    }
    out
}

#[test]
fn same_inputs_give_bit_identical_sensors() {
    let mut a = sim();
    let first = episode(&mut a, 0.03);
    let _other = episode(&mut a, -0.05);
    let after_reset = episode(&mut a, 0.03);
    let mut b = sim();
    let fresh = episode(&mut b, 0.03);
    // PartialEq on f64 fields: bit-identical except for NaN, and no sensor is NaN here
    assert!(
        first
            .iter()
            .flat_map(|s| s.joints.position.iter())
            .all(|v| v.is_finite())
    );
    assert!(first == after_reset, "same simulator, after a reset");
    assert!(first == fresh, "a second simulator");
    println!(
        "{} samples identical; final distance {:.6} m",
        first.len(),
        first.last().unwrap().truth.distance
    );
}
