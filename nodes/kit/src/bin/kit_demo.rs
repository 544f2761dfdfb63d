//! The smallest toddler node: what a node's `main.rs` looks like, and the
//! process the kit's bad-input and loopback tests start.
//!
//! It declares a few typed parameters, prints them, then publishes
//! `std_msgs/msg/String` on `chatter` every 100 ms for `linger_ms` (or until
//! SIGINT/SIGTERM) and exits cleanly.

use std::process::ExitCode;
use std::time::{Duration, Instant};

use toddler_kit::params::ParamDecl;
use toddler_kit::{Kit, KitError, qos, run};
use toddler_msgs::ros::StringMsg;

fn main() -> ExitCode {
    run(|| {
        let mut kit = Kit::from_env(
            "kit_demo",
            vec![
                ParamDecl::integer("seed", 1, "Random seed").int_range(0, 1_000_000),
                ParamDecl::double("rate", 0.5, "A rate in [0, 1]").range(0.0, 1.0),
                ParamDecl::string("label", "hello", "Text published on chatter"),
                ParamDecl::integer("linger_ms", 0, "How long to publish before exiting (ms)").int_range(0, 3_600_000),
            ],
        )?;
        let p = kit.params();
        println!(
            "kit_demo ok: node={} seed={} rate={} label={} use_sim_time={}",
            kit.names().fully_qualified_node_name(),
            p.integer("seed"),
            p.double("rate"),
            p.string("label"),
            p.bool("use_sim_time")
        );
        let (label, linger) = (
            p.string("label").to_owned(),
            Duration::from_millis(p.integer("linger_ms") as u64),
        );
        let chatter = kit.publisher::<StringMsg>("chatter", qos::sensor())?;
        tracing::info!("publishing '{label}' on chatter for {linger:?}");
        let start = Instant::now();
        while start.elapsed() < linger && !kit.shutdown().requested() {
            chatter
                .publish(StringMsg { data: label.clone() })
                .map_err(|e| KitError::Dds(e.to_string()))?;
            kit.serve_parameters()?;
            std::thread::sleep(Duration::from_millis(100));
        }
        tracing::info!("kit_demo done");
        Ok(())
    })
}
