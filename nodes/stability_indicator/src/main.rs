//! The `stability_indicator` node: answers every sensor sample with its
//! reward (Eq. 30) and ends-of-episode with a summary (docs/protocol.md).

use std::process::ExitCode;
use std::time::Duration;

use toddler_kit::params::{ParamDecl, Params};
use toddler_kit::shutdown::Shutdown;
use toddler_kit::waiter::{Waiter, take};
use toddler_kit::{Kit, KitError, qos};
use toddler_stability::IndicatorConfig;
use toddler_stability::node::{IndicatorNode, Part};

fn decls() -> Vec<ParamDecl> {
    let d = IndicatorConfig::default();
    vec![
        // A lockstep node waits for its samples on its main thread.
        toddler_kit::inline_event_loop_decl(true),
        toddler_kit::sched::sched_slice_decl(),
        ParamDecl::double(
            "fall_acc_x",
            d.fall_acc_x,
            "|accX| (NAO units, 70 = 9.8 m/s^2) that means falling (paper: 25)",
        )
        .range(0.0, 1000.0),
        ParamDecl::double(
            "fall_acc_y",
            d.fall_acc_y,
            "|accY| (NAO units) that means falling (paper: 50)",
        )
        .range(0.0, 1000.0),
        ParamDecl::double(
            "acc_filter_tau",
            d.acc_filter_tau,
            "Low-pass time constant (s) before the fall rule; 0 = raw as printed",
        )
        .range(0.0, 10.0),
        ParamDecl::double(
            "min_com_height",
            d.min_com_height,
            "Fall if the CoM height along the slope normal is below this (m); 0 = off",
        )
        .range(0.0, 1.0),
        ParamDecl::double(
            "max_tilt",
            d.max_tilt,
            "Fall if the torso tilts more than this from the slope normal (rad); 0 = off",
        )
        .range(0.0, 3.2),
        ParamDecl::double("gamma", d.gamma, "Discount of the summary's return R = sum gamma^l r_l").range(0.0, 1.0),
        ParamDecl::bool(
            "r_acc_zero_beyond_thresholds",
            d.r_acc_zero_beyond_thresholds,
            "Score r_acc 0 for a raw reading at or beyond fall_acc_x / fall_acc_y that the low-passed fall rule \
             lets through (outside Eq. 30's domain); false: by the cosine as any other",
        ),
    ]
}

/// The paper's rule as printed is `acc_filter_tau:=0.0 min_com_height:=0.0 max_tilt:=0.0`.
fn config(p: &Params) -> IndicatorConfig {
    IndicatorConfig {
        fall_acc_x: p.double("fall_acc_x"),
        fall_acc_y: p.double("fall_acc_y"),
        acc_filter_tau: p.double("acc_filter_tau"),
        min_com_height: p.double("min_com_height"),
        max_tilt: p.double("max_tilt"),
        gamma: p.double("gamma"),
        r_acc_zero_beyond_thresholds: p.bool("r_acc_zero_beyond_thresholds"),
    }
}

fn main() -> ExitCode {
    toddler_kit::run(|| {
        let setup = Kit::setup_from_env("stability_indicator", decls())?;
        let cfg = config(setup.params());
        if setup.check_only() {
            return Ok(());
        }
        let mut kit = setup.start(Shutdown::install()?)?;
        tracing::info!("fall rule {cfg:?}");
        let mut node = IndicatorNode::new(cfg);
        let mut imu = kit.subscription("imu", qos::lockstep_input())?;
        let mut truth = kit.subscription("ground_truth", qos::lockstep_input())?;
        let mut events = kit.subscription("episode", qos::event())?;
        let rewards = kit.publisher("reward", qos::command())?;
        let summaries = kit.publisher("episode_summary", qos::event())?;
        let mut waiter = Waiter::new()?;
        waiter.register(&mut imu)?;
        waiter.register(&mut truth)?;
        waiter.register(&mut events)?;
        let dds = |e: &dyn std::fmt::Display| KitError::Dds(e.to_string());
        while !kit.shutdown().requested() {
            while let Some(ev) = take(&events, "episode")? {
                if let Some(summary) = node.on_event(&ev) {
                    summaries.publish(summary).map_err(|e| dds(&e))?;
                }
            }
            loop {
                let part = match take(&imu, "imu")? {
                    Some(m) => Part::Imu(m),
                    None => match take(&truth, "ground_truth")? {
                        Some(m) => Part::Truth(m),
                        None => break,
                    },
                };
                if let Some(r) = node.on_part(part) {
                    rewards.publish(r).map_err(|e| dds(&e))?;
                }
            }
            kit.serve_parameters()?;
            waiter.wait(Duration::from_millis(100))?;
        }
        Ok(())
    })
}
