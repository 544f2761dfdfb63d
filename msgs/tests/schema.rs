//! The ros2msg schema text follows the MCAP / rosbag2 layout exactly.

use toddler_msgs::{CpgState, cdr, definition::schema_text, ros::*};

#[test]
fn tfmessage_schema_lists_each_dependency_once_depth_first() {
    let text = schema_text("tf2_msgs/msg/TFMessage").unwrap();
    let sep = "=".repeat(80);
    let headers: Vec<&str> = text.lines().filter(|l| l.starts_with("MSG: ")).collect();
    assert_eq!(
        headers,
        [
            "MSG: geometry_msgs/TransformStamped",
            "MSG: std_msgs/Header",
            "MSG: builtin_interfaces/Time",
            "MSG: geometry_msgs/Transform",
            "MSG: geometry_msgs/Vector3",
            "MSG: geometry_msgs/Quaternion",
        ]
    );
    assert!(text.starts_with("geometry_msgs/TransformStamped[] transforms\n"));
    assert_eq!(text.matches(&format!("\n{sep}\nMSG: ")).count(), 6);
    assert!(text.contains("float64 w 1\n"));
}

#[test]
fn project_schema_resolves_nested_standard_types() {
    let text = schema_text("toddler_msgs/msg/GroundTruth").unwrap();
    for dep in [
        "std_msgs/Header",
        "builtin_interfaces/Time",
        "geometry_msgs/Pose",
        "geometry_msgs/Point",
        "geometry_msgs/Quaternion",
    ] {
        assert_eq!(text.matches(&format!("MSG: {dep}\n")).count(), 1, "{dep}");
    }
}

#[test]
fn cdr_matches_the_hand_checked_bytes() {
    // notes/mcap.md checked these 52 bytes by hand.
    let js = JointState {
        header: Header::new(Time { sec: 1, nanosec: 2 }, "a"),
        name: vec!["j".into()],
        position: vec![1.5],
        velocity: vec![],
        effort: vec![],
    };
    let bytes = cdr::to_cdr(&js);
    let expected: Vec<u8> = [
        "00 01 00 00",
        "01 00 00 00 02 00 00 00",
        "02 00 00 00 61 00 00 00",
        "01 00 00 00 02 00 00 00 6a 00 00 00",
        "01 00 00 00",
        "00 00 00 00 00 00 f8 3f",
        "00 00 00 00",
        "00 00 00 00",
    ]
    .join(" ")
    .split(' ')
    .map(|h| u8::from_str_radix(h, 16).unwrap())
    .collect();
    assert_eq!(bytes, expected);
    assert_eq!(cdr::from_cdr::<JointState>(&bytes).unwrap(), js);
}

#[test]
fn fixed_arrays_round_trip_without_length_prefix() {
    let mut m = CpgState {
        z: [1.0, 2.0, 3.0, 4.0],
        ..Default::default()
    };
    m.offsets[9] = -0.25;
    let bytes = cdr::to_cdr(&m);
    assert_eq!(cdr::from_cdr::<CpgState>(&bytes).unwrap(), m);
    // encapsulation 4 + stamp 8 + empty frame_id 5, padded to 16 + episode, step 8 = 24, then 68 float64
    assert_eq!(bytes.len(), 4 + 24 + 68 * 8);
}

#[test]
fn truncated_payload_is_an_error() {
    let bytes = cdr::to_cdr(&Clock {
        clock: Time { sec: 3, nanosec: 4 },
    });
    assert!(cdr::from_cdr::<Clock>(&bytes[..bytes.len() - 1]).is_err());
    assert!(cdr::from_cdr::<Clock>(&[0, 1]).is_err());
}

#[test]
fn message_length_separates_a_message_from_transport_padding() {
    let s = StringMsg { data: "abcde".into() };
    let mut bytes = cdr::to_cdr(&s);
    let n = bytes.len();
    bytes.extend_from_slice(&[0, 0, 0]);
    assert_eq!(toddler_msgs::cdr_message_len("std_msgs/msg/String", &bytes).unwrap(), n);
    assert!(toddler_msgs::cdr_message_len("no/msg/Such", &bytes).is_err());
    assert!(toddler_msgs::cdr_message_len("std_msgs/msg/String", &bytes[..6]).is_err());
}
