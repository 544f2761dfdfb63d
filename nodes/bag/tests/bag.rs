//! A recorded episode reads back with the mcap crate exactly as written,
//! with the layout Foxglove and rosbag2 rely on.

use std::collections::BTreeMap;

use toddler_bag::{EpisodeBag, OfferedQos};
use toddler_msgs::cdr::to_cdr;
use toddler_msgs::ros::{Header, JointState, StringMsg, Time};

fn write_episode(dir: &std::path::Path) -> std::path::PathBuf {
    let meta = BTreeMap::from([
        ("episode".to_string(), "3".to_string()),
        ("seed".to_string(), "1".to_string()),
    ]);
    let mut bag = EpisodeBag::create(&dir.join("episode_0003.mcap"), &meta).unwrap();
    bag.write(
        "/robot_description",
        "std_msgs/msg/String",
        OfferedQos::LATCHED,
        0,
        &to_cdr(&StringMsg {
            data: "<robot/>".into(),
        }),
    )
    .unwrap();
    for k in 0..500u64 {
        let t = k * 10_000_000;
        let js = JointState {
            header: Header::new(Time::from_nanos(t), ""),
            name: vec!["LHipPitch".into()],
            position: vec![k as f64 * 1e-3],
            ..Default::default()
        };
        bag.write(
            "/joint_states",
            "sensor_msgs/msg/JointState",
            OfferedQos::SENSOR,
            t,
            &to_cdr(&js),
        )
        .unwrap();
    }
    assert!(
        !dir.join("episode_0003.mcap").exists(),
        "final name appears only when finished"
    );
    bag.finish(&BTreeMap::from([("complete".to_string(), "true".to_string())]))
        .unwrap()
}

#[test]
fn episode_reads_back_with_summary_schemas_qos_and_metadata() {
    let dir = tempfile::tempdir().unwrap();
    let path = write_episode(dir.path());
    let bytes = std::fs::read(&path).unwrap();
    let summary = mcap::Summary::read(&bytes).unwrap().expect("summary section present");
    let stats = summary.stats.as_ref().unwrap();
    assert_eq!(stats.message_count, 501);
    assert_eq!(stats.message_start_time, 0);
    assert_eq!(stats.message_end_time, 499 * 10_000_000);
    let js = summary.channels.values().find(|c| c.topic == "/joint_states").unwrap();
    assert_eq!(js.message_encoding, "cdr");
    let schema = js.schema.as_ref().unwrap();
    assert_eq!(
        (schema.name.as_str(), schema.encoding.as_str()),
        ("sensor_msgs/msg/JointState", "ros2msg")
    );
    assert!(
        std::str::from_utf8(&schema.data)
            .unwrap()
            .contains("MSG: builtin_interfaces/Time")
    );
    let rd = summary
        .channels
        .values()
        .find(|c| c.topic == "/robot_description")
        .unwrap();
    assert!(rd.metadata["offered_qos_profiles"].contains("durability: 1"));
    assert!(js.metadata["offered_qos_profiles"].contains("durability: 2"));
    // The hash ROS 2 Jazzy itself reports for sensor_msgs/msg/JointState.
    assert_eq!(
        js.metadata["topic_type_hash"],
        "RIHS01_a13ee3a330e346c9d87b5aa18d24e11690752bd33a0350f11c5882bc9179260e"
    );
    assert_eq!(
        summary
            .metadata_indexes
            .iter()
            .map(|m| m.name.as_str())
            .collect::<Vec<_>>(),
        ["episode", "episode_end"]
    );
    assert!(!summary.chunk_indexes.is_empty(), "no chunks");
    for chunk in &summary.chunk_indexes {
        assert_eq!(chunk.compression, "zstd");
        assert!(chunk.message_start_time >= stats.message_start_time);
        assert!(chunk.message_end_time >= chunk.message_start_time);
    }
    let mut n = 0;
    for m in mcap::MessageStream::new(&bytes).unwrap() {
        let m = m.unwrap();
        assert_eq!(m.log_time, m.publish_time);
        assert_eq!(&m.data[..4], &[0, 1, 0, 0]);
        n += 1;
    }
    assert_eq!(n, 501);
}

#[test]
fn no_chunk_starts_before_the_first_message_even_with_late_epoch() {
    // Times far from 0: an empty chunk would show up as a chunk index at 0.
    let dir = tempfile::tempdir().unwrap();
    let mut bag = EpisodeBag::create(&dir.path().join("e.mcap"), &BTreeMap::new()).unwrap();
    let base = 1_700_000_000_000_000_000u64;
    for k in 0..2000u64 {
        bag.write(
            "/clock",
            "rosgraph_msgs/msg/Clock",
            OfferedQos::SENSOR,
            base + k,
            &to_cdr(&Time::from_nanos(base + k)),
        )
        .unwrap();
    }
    let path = bag.finish(&BTreeMap::new()).unwrap();
    let bytes = std::fs::read(path).unwrap();
    let summary = mcap::Summary::read(&bytes).unwrap().unwrap();
    assert!(!summary.chunk_indexes.is_empty());
    assert!(summary.chunk_indexes.iter().all(|c| c.message_start_time >= base));
}

#[test]
fn a_topic_cannot_change_type_within_a_file() {
    let dir = tempfile::tempdir().unwrap();
    let mut bag = EpisodeBag::create(&dir.path().join("e.mcap"), &BTreeMap::new()).unwrap();
    bag.write(
        "/x",
        "std_msgs/msg/String",
        OfferedQos::SENSOR,
        1,
        &to_cdr(&StringMsg::default()),
    )
    .unwrap();
    let err = bag
        .write(
            "/x",
            "rosgraph_msgs/msg/Clock",
            OfferedQos::SENSOR,
            2,
            &to_cdr(&Time::default()),
        )
        .unwrap_err();
    assert!(err.to_string().contains("was recorded as std_msgs/msg/String"), "{err}");
    assert!(
        bag.write("/y", "no_such/msg/Type", OfferedQos::SENSOR, 3, &[0, 1, 0, 0])
            .unwrap_err()
            .to_string()
            .contains("no_such")
    );
}
