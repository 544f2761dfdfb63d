//! `/rosout` as rclcpp publishes it: records stamped with the system time even
//! on sim time (rcutils stamps logs so), and named after the node's logger
//! (`/rt/kit_demo` logs as `rt.kit_demo`), and kept for a console that joins
//! late as rcl keeps them (`rcl_qos_profile_rosout_default`).

mod common;

use std::time::{Duration, Instant, SystemTime, UNIX_EPOCH};

use common::{Proc, client_kit, domain};
use ros2_client::Log;
use toddler_kit::qos;
use toddler_msgs::ros::StringMsg;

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

/// Readers that join after a node wrote several records get all of them, in
/// order, not only the last, as a console started after a launch with rcl's
/// rosout profile expects: rcl keeps 1000 records for 10 s, ros2-client's
/// own rosout writer kept 1 (this test failed with it). The second reader
/// joins while the first is there, after RustDDS's writer trimmed the records
/// the first acknowledged to its depth (every 6 s; with no reader it trims
/// nothing).
#[test]
fn late_rosout_readers_get_the_records_written_before_they_joined() {
    let d = domain(12);
    let _node = Proc::spawn(DEMO, &["--ros-args", "-p", "linger_ms:=30000"], &d);
    let mut kit = client_kit("rosout_chatter_reader", &d);
    // kit_demo logs "node ... up" and "publishing ..." before its first
    // chatter sample: once one is here, both records were written.
    let chatter = kit
        .subscription::<StringMsg>("chatter", qos::sensor())
        .expect("chatter");
    let until = Instant::now() + Duration::from_secs(30);
    while !matches!(chatter.take(), Ok(Some(_))) {
        assert!(Instant::now() < until, "no chatter from kit_demo");
        std::thread::sleep(Duration::from_millis(20));
    }
    // Each reader in a participant of its own: RustDDS shares what one
    // reader received with the participant's later readers of the topic.
    let mut readers = vec![];
    for reader in ["first", "second"] {
        let mut kit = client_kit(&format!("rosout_{reader}_reader"), &d);
        let topic = kit.context().get_rosout_topic();
        let sub = kit
            .node_mut()
            .create_subscription::<Log>(&topic, Some(qos::rosout()))
            .expect("rosout subscription");
        let mut lines = vec![];
        let until = Instant::now() + Duration::from_secs(20);
        while Instant::now() < until && lines.len() < 2 {
            match sub.take() {
                Ok(Some((log, _))) if log.name == "kit_demo" => lines.push(log.msg),
                Ok(Some(_)) => {}
                _ => std::thread::sleep(Duration::from_millis(20)),
            }
        }
        assert!(
            lines.len() == 2
                && lines[0].contains("/kit_demo up on ROS_DOMAIN_ID")
                && lines[1].starts_with("publishing"),
            "the {reader} late reader: the start-up records, oldest first: {lines:?}"
        );
        // The first stays, past the writer's cache cleaning (with no reader
        // the writer trims nothing).
        readers.push((kit, sub));
        if reader == "first" {
            std::thread::sleep(Duration::from_secs(7));
        }
    }
}
