//! Controller time per control step: `Learner::on_sensors` = sensor neurons, actor
//! sampling and ∇ log π, 10 RK4 sub-steps of the CPG, outputs. Prints
//! `controller_step_us_p50: <v> us` and `controller_step_us_p99: <v> us`
//! (the `name: value unit` lines `launch-scripts/bench.sh` collects).
//!
//! `cargo run --release -p toddler_learner --bin controller_bench`

use std::hint::black_box;
use std::time::Instant;

use toddler_learner::{Learner, LearnerConfig, SensorInput};

const WARMUP: usize = 2_000;
const STEPS: usize = 50_000;
/// Steps per episode (30 s at 10 ms), so episode boundaries are part of the run.
const EPISODE: usize = 3_000;

fn main() {
    let mut learner = Learner::new(LearnerConfig::default(), 1).expect("default configuration is valid");
    let mut times = Vec::with_capacity(STEPS);
    let mut s = SensorInput {
        hip_pitch: [-0.45; 2],
        knee_pitch: [0.70; 2],
        ankle_pitch: [-0.35; 2],
        torso_pitch: 0.05,
        contact: [true; 2],
    };
    for k in 0..WARMUP + STEPS {
        if k % EPISODE == 0 {
            learner.begin_episode((k / EPISODE) as u32);
        }
        let t0 = Instant::now();
        let (cmd, _) = black_box(learner.on_sensors(black_box(&s)));
        let dt = t0.elapsed();
        learner.on_reward(4.5);
        // Close the loop: the measured joints follow the command.
        for leg in 0..2 {
            let o = 6 * leg;
            s.hip_pitch[leg] = cmd.positions[o + 2];
            s.knee_pitch[leg] = cmd.positions[o + 3];
            s.ankle_pitch[leg] = cmd.positions[o + 4];
            s.contact[leg] = cmd.positions[o + 2] > -0.47;
        }
        if k >= WARMUP {
            times.push(dt.as_secs_f64() * 1e6);
        }
    }
    times.sort_by(f64::total_cmp);
    let pct = |p: f64| times[((times.len() - 1) as f64 * p).round() as usize];
    println!("controller_step_us_p50: {:.3} us", pct(0.50));
    println!("controller_step_us_p99: {:.3} us", pct(0.99));
}
