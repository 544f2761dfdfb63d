//! Issue 3: bad commands never reach the physics. NaN/inf, unknown or repeated names, length
//! mismatches and targets outside the URDF limits are rejected whole (the last valid targets
//! hold) and counted per kind; the robot keeps standing when fed garbage.

mod common;
use common::*;
use toddler_sim::{CommandCounters, Rejection};

#[test]
fn rejects_and_counts() {
    let mut sim = sim();
    let names = sim.joint_names().to_vec();
    let held = sim.targets().to_vec();

    assert!(matches!(
        sim.command(&names[..3], &[0.0, 0.0]),
        Err(Rejection::LengthMismatch { names: 3, positions: 2 })
    ));
    assert!(matches!(
        sim.command(&["LKnee"], &[0.5]),
        Err(Rejection::UnknownJoint(_))
    ));
    let mut bad = held.clone();
    bad[joint(&sim, "LKneePitch")] = f64::NAN;
    assert!(matches!(sim.command(&names, &bad), Err(Rejection::NonFinite { .. })));
    bad[joint(&sim, "LKneePitch")] = f64::INFINITY;
    assert!(sim.command(&names, &bad).is_err());
    assert!(matches!(
        sim.command(&["LHipRoll", "LHipRoll"], &[0.1, 0.2]),
        Err(Rejection::DuplicateJoint(n)) if n == "LHipRoll"
    ));
    // Just past the knee's URDF limits [-0.0923279, 2.11255], on either side.
    for value in [2.11256, -0.0923280] {
        assert!(matches!(
            sim.command(&["LKneePitch", "LHipRoll"], &[value, 0.1]),
            Err(Rejection::OutOfRange { joint, upper: 2.11255, lower: -0.0923279, .. }) if joint == "LKneePitch"
        ));
    }
    assert_eq!(sim.targets(), &held[..], "rejected commands leave the targets alone");

    // The limits themselves are in range.
    let set = sim
        .command(&["LKneePitch", "RKneePitch", "LHipRoll"], &[2.11255, -0.0923279, 0.1])
        .unwrap();
    assert_eq!(set, 3);
    assert_eq!(sim.targets()[joint(&sim, "LKneePitch")], 2.11255);
    assert_eq!(sim.targets()[joint(&sim, "RKneePitch")], -0.0923279);
    assert_eq!(sim.targets()[joint(&sim, "LHipRoll")], 0.1);
    assert_eq!(
        *sim.counters(),
        CommandCounters {
            accepted: 1,
            rejected_length_mismatch: 1,
            rejected_unknown_joint: 1,
            rejected_duplicate_joint: 1,
            rejected_non_finite: 2,
            rejected_out_of_range: 2,
        }
    );
}

#[test]
fn keeps_standing_when_fed_garbage() {
    let mut sim = sim();
    let names = sim.joint_names().to_vec();
    let n = names.len();
    let mut rng = 12345u64;
    let mut next = || {
        rng = rng.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
        (rng >> 33) as f64 / (1u64 << 31) as f64
    };
    for k in 0..1000 {
        let garbage: Vec<f64> = (0..n).map(|_| next()).collect();
        let mut q = garbage.clone();
        q[k % n] = [f64::NAN, f64::INFINITY, f64::NEG_INFINITY][k % 3];
        let _ = sim.command(&names, &q);
        let _ = sim.command(&names[..n - 1], &garbage);
        let _ = sim.command(&["Nope"], &[garbage[0]]);
        let mut far = garbage.clone();
        far[k % n] += 10.0;
        let _ = sim.command(&names, &far);
        let twice = [names[k % n].as_str(), names[k % n].as_str()];
        let _ = sim.command(&twice, &[0.0, 0.0]);
        sim.step_control();
    }
    let c = *sim.counters();
    println!("{c:?}");
    assert_eq!(
        (
            c.accepted,
            c.rejected_non_finite,
            c.rejected_length_mismatch,
            c.rejected_unknown_joint,
            c.rejected_out_of_range,
            c.rejected_duplicate_joint
        ),
        (0, 1000, 1000, 1000, 1000, 1000)
    );
    assert!(upright(&sim));
    assert!(sim.sensors().truth.tilt < 0.15);
}

#[test]
fn right_hip_yaw_pitch_follows_the_left() {
    let mut sim = sim();
    sim.command(&["RHipYawPitch"], &[-0.3]).unwrap();
    run(&mut sim, 0.5);
    let (l, r) = (joint(&sim, "LHipYawPitch"), joint(&sim, "RHipYawPitch"));
    let q = &sim.sensors().joints.position;
    assert!(
        q[l].abs() < 0.01 && q[r].abs() < 0.01,
        "a command to RHipYawPitch alone does nothing"
    );
    sim.command(&["LHipYawPitch"], &[-0.3]).unwrap();
    run(&mut sim, 1.0);
    let q = &sim.sensors().joints.position;
    println!("HipYawPitch L {:.4} R {:.4}", q[l], q[r]);
    assert!(
        (q[l] + 0.3).abs() < 0.03 && (q[r] + 0.3).abs() < 0.03,
        "both follow LHipYawPitch"
    );
}
