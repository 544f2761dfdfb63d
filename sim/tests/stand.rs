//! Issue 3: stands 30 s on flat ground and on ±0.08 rad holding StandInit, upright (tilt from
//! the slope normal < 0.15 rad) and without creep (< 5 mm along the ground from 2 s to 30 s).

mod common;
use common::*;

fn stands_without_creep(slope: f64) {
    let mut sim = sim();
    sim.reset(slope, 1.0);
    let start = torso_on_ground(&sim, slope);
    let mut max_tilt: f64 = 0.0;
    let mut settled = start;
    for k in 1..=3000 {
        sim.step_control();
        max_tilt = max_tilt.max(sim.sensors().truth.tilt);
        if k == 200 {
            settled = torso_on_ground(&sim, slope);
        }
    }
    let end = torso_on_ground(&sim, slope);
    let settling = distance(start, settled);
    let creep = distance(settled, end);
    println!(
        "slope {slope:+.2}: settling 0-2 s {:.2} mm, creep 2-30 s {:.3} mm, max tilt {max_tilt:.3} rad, distance {:.4} m",
        settling * 1e3,
        creep * 1e3,
        sim.sensors().truth.distance
    );
    assert!(max_tilt < 0.15, "tilt {max_tilt}");
    assert!(creep < 0.005, "creep {creep} m");
}

#[test]
fn stands_on_flat_ground() {
    stands_without_creep(0.0);
}

#[test]
fn stands_uphill() {
    stands_without_creep(0.08);
}

#[test]
fn stands_downhill() {
    stands_without_creep(-0.08);
}
