//! Every Rust message type equals its `.msg` definition field by field: CDR
//! is positional, so a swapped or retyped field would corrupt silently.

use toddler_msgs::{EpisodeEvent, all_types, definition};

#[test]
fn every_rust_type_matches_its_definition_file() {
    for (type_name, rust_fields) in all_types() {
        let (fields, _) = definition::parse(type_name).unwrap();
        let from_file: Vec<(String, String)> = fields.into_iter().map(|f| (f.name, f.ty)).collect();
        let from_rust: Vec<(String, String)> = rust_fields.into_iter().map(|(n, t)| (n.to_string(), t)).collect();
        assert_eq!(from_rust, from_file, "{type_name}: Rust struct and .msg file differ");
    }
}

#[test]
fn every_definition_file_has_a_rust_type() {
    let rust: Vec<String> = all_types().iter().map(|(t, _)| t.to_string()).collect();
    for def in definition::all() {
        let covered = if def.contains("/srv/") {
            rust.contains(&format!("{def}_Request")) && rust.contains(&format!("{def}_Response"))
        } else {
            rust.contains(&def)
        };
        assert!(covered, "{def} has no Rust type");
    }
}

#[test]
fn constants_match_the_definition_file() {
    let (_, constants) = definition::parse("toddler_msgs/msg/EpisodeEvent").unwrap();
    let value = |n: &str| {
        constants
            .iter()
            .find(|c| c.name == n)
            .unwrap()
            .value
            .parse::<u8>()
            .unwrap()
    };
    assert_eq!(value("PHASE_START"), EpisodeEvent::PHASE_START);
    assert_eq!(value("PHASE_END"), EpisodeEvent::PHASE_END);
    assert_eq!(value("PHASE_ABORT"), EpisodeEvent::PHASE_ABORT);
}

#[test]
fn parse_keeps_field_order_and_types() {
    // The check above is only meaningful if parse() sees order and types.
    let (fields, _) = definition::parse("sensor_msgs/msg/JointState").unwrap();
    let names: Vec<_> = fields.iter().map(|f| f.name.as_str()).collect();
    assert_eq!(names, ["header", "name", "position", "velocity", "effort"]);
    assert_eq!(fields[0].ty, "std_msgs/Header");
    assert_eq!(fields[1].ty, "string[]");
}
