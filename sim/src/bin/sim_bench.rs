//! Physics benchmark for `launch-scripts/bench.sh`: a 30 s standing episode at the default
//! settings on one thread; prints the median and p99 wall time of one physics step and the
//! real-time factor of the physics (simulated s / wall s spent in physics steps).
//!
//! `cargo build --release -p toddler_sim --bin sim_bench && target/release/sim_bench`

use toddler_sim::{NaoSim, SimConfig};

fn main() {
    let cfg = SimConfig::default();
    let mut sim = NaoSim::from_urdf_str(NaoSim::default_urdf(), cfg.clone()).expect("default URDF builds");
    sim.record_step_times();
    let periods = (30.0 / cfg.control_period).round() as usize;
    for _ in 0..periods {
        sim.step_control();
    }
    let mut t = sim.step_times_us().to_vec();
    let wall_s: f64 = t.iter().sum::<f64>() * 1e-6;
    t.sort_by(f64::total_cmp);
    let pct = |p: f64| t[((t.len() - 1) as f64 * p).round() as usize];
    println!("sim_step_us_p50: {:.1} us", pct(0.5));
    println!("sim_step_us_p99: {:.1} us", pct(0.99));
    println!("sim_rtf: {:.1} x", t.len() as f64 * cfg.physics_dt / wall_s);
}
