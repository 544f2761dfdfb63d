//! Issue 3: no creep under walking too (distance walked is part of the reward). A scripted
//! stepping motion (weight shift, foot lift-off and impact every 0.5 s) for 20 s, on flat ground
//! and ±0.08 rad, must not topple the robot; once it stands still again the torso moves < 5 mm
//! along the ground from 2 s to 10 s after the motion stopped.

mod common;
use common::*;

fn steps_then_stands(slope: f64) {
    let mut sim = sim();
    sim.reset(slope, 1.0);
    let names = sim.joint_names().to_vec();
    let stand = sim.targets().to_vec();
    let mut airborne = [0usize; 2];
    for k in 0..2000 {
        let q = stepping_targets(&sim, &stand, k as f64 * 0.01);
        sim.command(&names, &q).unwrap();
        sim.step_control();
        assert!(upright(&sim), "fell at {:.2} s", sim.time());
        for (a, f) in airborne.iter_mut().zip(&sim.sensors().feet) {
            *a += usize::from(!f.contact);
        }
    }
    let moved = sim.sensors().truth.distance;
    sim.command(&names, &stand).unwrap();
    run(&mut sim, 2.0);
    let settled = torso_on_ground(&sim, slope);
    run(&mut sim, 8.0);
    let creep = distance(settled, torso_on_ground(&sim, slope));
    println!(
        "slope {slope:+.2}: feet airborne {:.0} % / {:.0} % of the stepping, distance {moved:+.3} m, creep after {:.3} mm",
        airborne[0] as f64 / 20.0,
        airborne[1] as f64 / 20.0,
        creep * 1e3
    );
    assert!(airborne.iter().all(|&a| a > 200), "both feet leave the ground");
    assert!(upright(&sim));
    assert!(creep < 0.005, "creep {creep} m");
}

#[test]
fn steps_on_flat_ground() {
    steps_then_stands(0.0);
}

#[test]
fn steps_uphill() {
    steps_then_stands(0.08);
}

#[test]
fn steps_downhill() {
    steps_then_stands(-0.08);
}
