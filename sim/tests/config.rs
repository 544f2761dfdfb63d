//! `SimConfig` as the node will read it (partial documents fall back to the defaults; bad
//! timing is refused), and joint limits that still hold when only armed near them.

mod common;
use common::*;
use toddler_sim::{NaoSim, SimConfig, SimError};

#[test]
fn partial_config_keeps_defaults_and_bad_timing_is_refused() {
    let cfg: SimConfig = serde_json::from_str(r#"{ "kp": 150.0, "physics_dt": 0.0025 }"#).unwrap();
    assert_eq!(
        cfg,
        SimConfig {
            kp: 150.0,
            physics_dt: 0.0025,
            ..SimConfig::default()
        }
    );
    assert_eq!(cfg.steps_per_control(), Ok(4));
    assert!(
        serde_json::from_str::<SimConfig>(r#"{ "kq": 1.0 }"#).is_err(),
        "unknown keys are errors"
    );
    let bad = SimConfig {
        physics_dt: 0.003,
        ..SimConfig::default()
    };
    assert!(matches!(
        NaoSim::from_urdf_str(NaoSim::default_urdf(), bad),
        Err(SimError::Config(_))
    ));
    let bad = SimConfig {
        welded_joints: vec!["l_sole_fixedjoint".into()],
        ..SimConfig::default()
    };
    assert!(matches!(
        NaoSim::from_urdf_str(NaoSim::default_urdf(), bad),
        Err(SimError::Config(_))
    ));
}

#[test]
fn limits_hold_when_the_servos_go_limp() {
    // No stiffness: the robot collapses and the knees fold onto their upper limit. Measured: the
    // knee overshoots its limit by 0.008 rad, worst joint 0.021 rad, bit-for-bit the same as with
    // `limit_margin: f64::INFINITY` (limits always armed).
    let cfg = SimConfig {
        kp: 0.0,
        kd: 0.05,
        ..SimConfig::default()
    };
    let mut sim = NaoSim::from_urdf_str(NaoSim::default_urdf(), cfg).unwrap();
    let urdf = urdf_rs::read_from_string(NaoSim::default_urdf()).unwrap();
    let limits: Vec<(f64, f64)> = sim
        .joint_names()
        .iter()
        .map(|n| {
            urdf.joints
                .iter()
                .find(|j| &j.name == n)
                .map(|j| (j.limit.lower, j.limit.upper))
                .unwrap()
        })
        .collect();
    let knee = joint(&sim, "LKneePitch");
    let (mut worst, mut max_knee) = (0.0f64, 0.0f64);
    for _ in 0..300 {
        sim.step_control();
        let q = &sim.sensors().joints.position;
        max_knee = max_knee.max(q[knee]);
        for (q, (lo, hi)) in q.iter().zip(&limits) {
            worst = worst.max(lo - q).max(q - hi);
        }
    }
    println!(
        "max LKneePitch {max_knee:.4} (limit {:.4}), worst violation {worst:.4} rad",
        limits[knee].1
    );
    assert!(max_knee > limits[knee].1 - 0.2, "the knee reached its limit region");
    assert!(worst < 0.03, "limit violated by {worst} rad");
}

#[test]
fn simulator_can_move_to_another_thread() {
    fn send<T: Send>(_: &T) {}
    send(&sim());
}
