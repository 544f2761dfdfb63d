//! Episode bookkeeping the node relies on: time and walked distance restart at 0 on `reset` and
//! on `restart_clock` (after settling), without touching the physics; physics steps are counted
//! over the simulator's life.

mod common;
use common::*;

#[test]
fn reset_and_restart_clock_zero_time_and_distance() {
    let mut sim = sim();
    let per_control = (sim.config().control_period / sim.config().physics_dt).round() as u64;
    run(&mut sim, 1.0);
    assert_eq!(sim.physics_steps(), 100 * per_control);
    let before = sim.sensors().truth.torso_position;
    sim.restart_clock();
    assert_eq!(sim.time(), 0.0);
    assert_eq!(sim.sensors().time, 0.0);
    assert_eq!(sim.sensors().truth.distance, 0.0);
    assert_eq!(sim.sensors().truth.torso_position, before, "physics untouched");
    sim.step_control();
    assert_eq!(sim.time(), sim.config().control_period);
    assert!(sim.sensors().truth.distance.abs() < 1e-4);
    sim.reset(0.05, 1.0);
    assert_eq!((sim.time(), sim.sensors().truth.distance), (0.0, 0.0));
    assert_eq!(
        sim.physics_steps(),
        101 * per_control,
        "counted over the simulator's life"
    );
}
