//! Issue 3: standing still, the FSRs of both feet sum to m·g within 3 % and the accelerometer
//! reads gravity in the torso frame within 2 %.

mod common;
use common::*;
use rapier3d::glamx::{DQuat, DVec3};

#[test]
fn fsr_sum_is_weight_and_accelerometer_reads_gravity() {
    let mut sim = sim();
    run(&mut sim, 3.0);
    let weight = sim.total_mass() * G;
    let mut worst_fsr: f64 = 0.0;
    let mut worst_acc: f64 = 0.0;
    for _ in 0..100 {
        sim.step_control();
        let s = sim.sensors();
        let fsr: f64 = s.feet.iter().flat_map(|f| f.fsr).sum();
        let total: f64 = s.feet.iter().map(|f| f.total).sum();
        assert!(
            (fsr - total).abs() < 1e-9 * weight,
            "FSRs carry all of the contact force"
        );
        assert!(s.feet.iter().all(|f| f.contact));
        worst_fsr = worst_fsr.max((fsr - weight).abs() / weight);
        // gravity in the torso frame, from the true torso orientation
        let [x, y, z, w] = s.imu.orientation;
        let g_torso = DQuat::from_xyzw(x, y, z, w).inverse() * DVec3::new(0.0, 0.0, G);
        let acc = DVec3::from_array(s.imu.linear_acceleration);
        worst_acc = worst_acc.max((acc - g_torso).length() / G);
    }
    println!(
        "mass {:.4} kg, worst |ΣFSR − m·g|/m·g {:.4}, worst |acc − g|/g {:.4}",
        sim.total_mass(),
        worst_fsr,
        worst_acc
    );
    let s = sim.sensors();
    println!(
        "left {:?} right {:?} acc {:?}",
        s.feet[0], s.feet[1], s.imu.linear_acceleration
    );
    assert!(worst_fsr < 0.03);
    assert!(worst_acc < 0.02);
}
