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

/// `q` = [x, y, z, w] applied to `v`.
fn rotate(q: [f64; 4], v: [f64; 3]) -> [f64; 3] {
    let cross = |a: [f64; 3], b: [f64; 3]| {
        [
            a[1] * b[2] - a[2] * b[1],
            a[2] * b[0] - a[0] * b[2],
            a[0] * b[1] - a[1] * b[0],
        ]
    };
    let u = [q[0], q[1], q[2]];
    let t = cross(u, v).map(|c| 2.0 * c);
    let ut = cross(u, t);
    [0, 1, 2].map(|i| v[i] + q[3] * t[i] + ut[i])
}

/// world → ground (what a viewer's grid is put on): +x tilted uphill by the
/// slope, and the robot starts the same height above that plane on every
/// slope (it is placed on the ground's frame, so this checks that the frame
/// published is that one, origin included).
#[test]
fn ground_frame_is_the_tilted_ground() {
    let mut sim = sim();
    let mut heights = Vec::new();
    for slope in [0.0, 0.08, -0.08] {
        sim.reset(slope, 1.0);
        let g = sim.ground_transform();
        assert_eq!((g.parent, g.child), ("world", "ground"));
        assert_eq!(g.translation, [0.0; 3]);
        let x = rotate(g.rotation, [1.0, 0.0, 0.0]);
        for (got, want) in x.iter().zip([slope.cos(), 0.0, slope.sin()]) {
            assert!((got - want).abs() < 1e-12, "slope {slope}: ground +x {x:?}");
        }
        // The root link in the ground frame: rotate back by the inverse.
        let root = &sim.transforms()[0];
        let inv = [-g.rotation[0], -g.rotation[1], -g.rotation[2], g.rotation[3]];
        heights.push(rotate(inv, root.translation)[2]);
    }
    assert!(heights[0] > 0.2, "root above the ground: {heights:?}");
    assert!(
        heights.iter().all(|h| (h - heights[0]).abs() < 1e-6),
        "root height above the ground by slope: {heights:?}"
    );
}
