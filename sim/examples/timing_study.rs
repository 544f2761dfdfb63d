//! The measurements behind `SimConfig::default()`'s timing (see sim/README.md): for each
//! candidate physics step / substep count, a 30 s stand on 0 and ±0.08 rad (settling, creep,
//! tilt), a scripted stepping motion (weight shift, foot lift and drop at 1 Hz, then 10 s of
//! standing to see whether it creeps afterwards), forward pushes, and the median physics step.
//!
//! `cargo run --release -p toddler_sim --example timing_study [--mimic-constraint] [--weld-hip-yaw-pitch] [dt_ms:iters ...]`

#[path = "../tests/common/mod.rs"]
mod common;
use common::{distance, stepping_targets, torso_on_ground as ground_xy, upright};
use toddler_sim::{NaoSim, SimConfig};

struct Stand {
    settle: f64,
    creep: f64,
    max_tilt: f64,
    fell: bool,
}

fn fallen(sim: &NaoSim) -> bool {
    !upright(sim)
}

fn stand(cfg: &SimConfig, slope: f64) -> Stand {
    let mut sim = NaoSim::from_urdf_str(NaoSim::default_urdf(), cfg.clone()).unwrap();
    sim.reset(slope, 1.0);
    let p0 = ground_xy(&sim, slope);
    let (mut p2, mut max_tilt, mut fell) = (p0, 0.0f64, false);
    for k in 1..=3000 {
        sim.step_control();
        if k == 200 {
            p2 = ground_xy(&sim, slope);
        }
        max_tilt = max_tilt.max(sim.sensors().truth.tilt);
        fell |= fallen(&sim);
    }
    Stand {
        settle: distance(p0, p2),
        creep: distance(p2, ground_xy(&sim, slope)),
        max_tilt,
        fell,
    }
}

/// `common::stepping_targets` for 20 s, then StandInit for 10 s.
/// Returns (fell, drift during stepping, creep 2..10 s after).
fn stepping(cfg: &SimConfig) -> (bool, f64, f64) {
    let mut sim = NaoSim::from_urdf_str(NaoSim::default_urdf(), cfg.clone()).unwrap();
    let names: Vec<String> = sim.joint_names().to_vec();
    let stand: Vec<f64> = sim.targets().to_vec();
    let mut fell = false;
    let p0 = ground_xy(&sim, 0.0);
    for k in 0..2000 {
        let q = stepping_targets(&sim, &stand, k as f64 * 0.01);
        sim.command(&names, &q).unwrap();
        sim.step_control();
        fell |= fallen(&sim);
    }
    let drift = distance(p0, ground_xy(&sim, 0.0));
    sim.command(&names, &stand).unwrap();
    let mut p2 = [0.0; 2];
    for k in 1..=1000 {
        sim.step_control();
        if k == 200 {
            p2 = ground_xy(&sim, 0.0);
        }
        fell |= fallen(&sim);
    }
    (fell, drift, distance(p2, ground_xy(&sim, 0.0)))
}

/// Forward push of `p` N·s (force 10·p N for 0.1 s) at 2 s; fell within 5 s?
fn push(cfg: &SimConfig, p: f64) -> bool {
    let mut sim = NaoSim::from_urdf_str(NaoSim::default_urdf(), cfg.clone()).unwrap();
    let mut fell = false;
    for k in 0..700 {
        sim.set_torso_force(if (200..210).contains(&k) {
            [10.0 * p, 0.0, 0.0]
        } else {
            [0.0; 3]
        });
        sim.step_control();
        fell |= fallen(&sim);
    }
    fell
}

/// Torso roll/pitch proxy (tilt, rad) and left-foot load share over 5 s of the stepping motion,
/// one sample per control period: compared against a 1 ms reference to see how far a setting's
/// dynamics are from converged ones.
fn stepping_trace(cfg: &SimConfig) -> Vec<[f64; 2]> {
    let mut sim = NaoSim::from_urdf_str(NaoSim::default_urdf(), cfg.clone()).unwrap();
    let names: Vec<String> = sim.joint_names().to_vec();
    let stand: Vec<f64> = sim.targets().to_vec();
    (0..500)
        .map(|k| {
            let q = stepping_targets(&sim, &stand, k as f64 * 0.01);
            sim.command(&names, &q).unwrap();
            sim.step_control();
            let s = sim.sensors();
            let load = s.feet[0].total / (s.feet[0].total + s.feet[1].total).max(1.0);
            [s.truth.tilt, load]
        })
        .collect()
}

fn rms_diff(a: &[[f64; 2]], b: &[[f64; 2]]) -> [f64; 2] {
    let n = a.len() as f64;
    [0, 1].map(|i| (a.iter().zip(b).map(|(x, y)| (x[i] - y[i]).powi(2)).sum::<f64>() / n).sqrt())
}

fn median_step_us(cfg: &SimConfig) -> f64 {
    let mut sim = NaoSim::from_urdf_str(NaoSim::default_urdf(), cfg.clone()).unwrap();
    sim.record_step_times();
    for _ in 0..3000 {
        sim.step_control();
    }
    let mut t = sim.step_times_us().to_vec();
    t.sort_by(f64::total_cmp);
    t[t.len() / 2]
}

fn main() {
    let mut base = SimConfig::default();
    let mut args: Vec<String> = std::env::args().skip(1).collect();
    args.retain(|a| match a.as_str() {
        "--mimic-constraint" => {
            base.mimic_constraint = true;
            false
        }
        "--weld-hip-yaw-pitch" => {
            base.welded_joints
                .extend(["LHipYawPitch".to_string(), "RHipYawPitch".to_string()]);
            false
        }
        _ => true,
    });
    let candidates: Vec<(f64, usize)> = if args.is_empty() {
        vec![
            (2.0, 1),
            (2.5, 1),
            (10.0 / 3.0, 1),
            (5.0, 1),
            (5.0, 2),
            (10.0, 1),
            (10.0, 2),
        ]
    } else {
        args.iter()
            .map(|a| {
                let (d, i) = a.split_once(':').unwrap();
                (d.parse().unwrap(), i.parse().unwrap())
            })
            .collect()
    };
    let reference = stepping_trace(&SimConfig {
        physics_dt: 0.001,
        ..base.clone()
    });
    println!(
        "dt_ms iters | stand 0 / +0.08 / -0.08: settle mm, creep mm, max tilt, fell | stepping: fell, drift mm, creep after mm | rms vs 1 ms over 5 s of stepping: tilt mrad, left load share % | push 1 / 2 / 3 N·s fell | median µs, RTF"
    );
    for (dt_ms, iters) in candidates {
        let cfg = SimConfig {
            physics_dt: dt_ms / 1000.0,
            solver_iterations: iters,
            ..base.clone()
        };
        let mut line = format!("{dt_ms:.2} {iters} |");
        for slope in [0.0, 0.08, -0.08] {
            let s = stand(&cfg, slope);
            line += &format!(
                " {:.2} {:.3} {:.3} {} /",
                s.settle * 1e3,
                s.creep * 1e3,
                s.max_tilt,
                if s.fell { "FELL" } else { "ok" }
            );
        }
        let (fell, drift, creep) = stepping(&cfg);
        line += &format!(
            " | {} {:.1} {:.3} |",
            if fell { "FELL" } else { "ok" },
            drift * 1e3,
            creep * 1e3
        );
        let [tilt, share] = rms_diff(&stepping_trace(&cfg), &reference);
        line += &format!(" {:.1} {:.1} |", tilt * 1e3, share * 100.0);
        for p in [1.0, 2.0, 3.0] {
            line += if push(&cfg, p) { " FELL" } else { " ok" };
        }
        let us = median_step_us(&cfg);
        line += &format!(" | {us:.1} {:.1}", dt_ms * 1e3 / us);
        println!("{line}");
    }
    let mut sim = NaoSim::from_urdf_str(NaoSim::default_urdf(), base).unwrap();
    let t0 = std::time::Instant::now();
    for k in 0..1000 {
        sim.reset(0.001 * (k % 80) as f64, 1.0);
    }
    println!(
        "reset (world rebuild + first sample): {:.1} µs",
        t0.elapsed().as_secs_f64() * 1e3
    );
}
