//! Issue 3: a scripted weight shift (hip and ankle roll) moves the load from one foot to the
//! other, as the FSRs show. With both soles flat the split is statically indeterminate (two
//! stiff legs on the ground): 0.25 rad moves about three quarters of the weight onto one foot;
//! unloading a foot completely needs the other leg shortened, as in a step.

mod common;
use common::*;

/// Ramps both hip rolls to `roll` and both ankle rolls to `-roll` over 1 s (soles stay parallel
/// to the ground; positive roll moves the pelvis to the right, over the right foot), holds 1 s,
/// returns the mean FSR load per foot `[left, right]` over the last 0.5 s.
fn shift(sim: &mut toddler_sim::NaoSim, roll: f64) -> [f64; 2] {
    let names = sim.joint_names().to_vec();
    let (hl, hr, al, ar) = (
        joint(sim, "LHipRoll"),
        joint(sim, "RHipRoll"),
        joint(sim, "LAnkleRoll"),
        joint(sim, "RAnkleRoll"),
    );
    let start = sim.targets()[hl];
    let mut load = [0.0; 2];
    for k in 1..=200 {
        let r = start + (roll - start) * (k as f64 / 100.0).min(1.0);
        let mut q = sim.targets().to_vec();
        (q[hl], q[hr], q[al], q[ar]) = (r, r, -r, -r);
        sim.command(&names, &q).unwrap();
        sim.step_control();
        if k > 150 {
            for (l, f) in load.iter_mut().zip(&sim.sensors().feet) {
                *l += f.fsr.iter().sum::<f64>() / 50.0;
            }
        }
    }
    load
}

#[test]
fn weight_shift_moves_the_load_between_feet() {
    let mut sim = sim();
    run(&mut sim, 1.0);
    let weight = sim.total_mass() * G;
    let even = [sim.sensors().feet[0].total, sim.sensors().feet[1].total];
    let right = shift(&mut sim, 0.25);
    let left = shift(&mut sim, -0.25);
    println!("FSR load left/right foot, N: standing {even:.1?}, shifted right {right:.1?}, shifted left {left:.1?}");
    assert!(even[0] > 0.4 * weight && even[1] > 0.4 * weight);
    assert!(right[1] > 0.7 * weight && right[0] < 0.3 * weight);
    assert!(left[0] > 0.7 * weight && left[1] < 0.3 * weight);
    assert!(upright(&sim));
}
