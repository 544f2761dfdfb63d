//! `/rosout` as rclcpp publishes it: records stamped with the system time even
//! on sim time (rcutils stamps logs so), and named after the node's logger
//! (`/rt/kit_demo` logs as `rt.kit_demo`).

mod common;

use std::time::{Duration, Instant, SystemTime, UNIX_EPOCH};

use common::{Proc, client_kit, domain};
use ros2_client::Log;

const DEMO: &str = env!("CARGO_BIN_EXE_kit_demo");

#[test]
fn rosout_records_carry_system_time_and_the_logger_name_on_sim_time() {
    let d = domain(11);
    // On sim time, and no /clock publisher: node time stays 0.
    let _node = Proc::spawn(
        DEMO,
        &[
            "--ros-args",
            "-r",
            "__ns:=/rt",
            "-p",
            "use_sim_time:=true",
            "-p",
            "linger_ms:=30000",
        ],
        &d,
    );
    let mut kit = client_kit("rosout_reader", &d);
    let topic = kit.context().get_rosout_topic();
    // Transient local, as the rosout writer: the node's start-up line is in
    // its history.
    let sub = kit
        .node_mut()
        .create_subscription::<Log>(&topic, None)
        .expect("rosout subscription");
    let until = Instant::now() + Duration::from_secs(30);
    let record = loop {
        assert!(Instant::now() < until, "no /rosout record from rt.kit_demo");
        match sub.take() {
            Ok(Some((log, _))) if log.name.ends_with("kit_demo") => break log,
            _ => std::thread::sleep(Duration::from_millis(20)),
        }
    };
    assert_eq!(record.name, "rt.kit_demo", "the rclcpp logger name");
    let now_ns = SystemTime::now().duration_since(UNIX_EPOCH).unwrap().as_nanos() as i64;
    let age = (now_ns - record.stamp.to_nanos()) as f64 * 1e-9;
    assert!(
        (0.0..60.0).contains(&age),
        "stamped with the system time, not the node's sim time: {age} s old ({:?})",
        record.stamp
    );
}
