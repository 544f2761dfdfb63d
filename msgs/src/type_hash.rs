//! REP-2011 type hashes (`RIHS01_<sha256>`) of the embedded message
//! definitions, as ROS 2 Jazzy and later send them in every endpoint's
//! USER_DATA (`typehash=RIHS01_…;`) and rosbag2 writes them into a bag's
//! channel metadata (`topic_type_hash`).
//!
//! The hash is the SHA-256 of the type description: the type's fields and
//! those of every type it refers to (sorted by name), without default values
//! or constants, written as Python's `json.dumps` writes it
//! (`rosidl_generator_type_description`). The Cyclone DDS interop peer
//! (`tests/interop/peer.py`) checks every topic type's hash against rosbags'
//! independent implementation, and the bag validator every recorded one.

use sha2::{Digest, Sha256};

use crate::definition::{self, DefinitionError};

/// `type_id` of a primitive (`type_description_interfaces/msg/FieldType`).
fn primitive_id(base: &str) -> Option<u8> {
    Some(match base {
        "int8" => 2,
        "uint8" => 3,
        "int16" => 4,
        "uint16" => 5,
        "int32" => 6,
        "uint32" => 7,
        "int64" => 8,
        "uint64" => 9,
        "float32" => 10,
        "float64" => 11,
        // rosidl turns a .msg `char` into an IDL uint8 before describing it
        // (Jazzy's std_msgs/msg/Char hashes as `uint8 data`; rosbags says 13).
        "char" => 3,
        "bool" => 15,
        "byte" => 16,
        "string" => 17,
        "wstring" => 18,
        _ => return None,
    })
}
const NESTED_TYPE: u8 = 1;
const BOUNDED_STRING: u8 = 21;
const BOUNDED_WSTRING: u8 = 22;
/// Added to a `type_id` for `T[N]`, `T[<=N]` and `T[]`.
const FIXED_ARRAY: u8 = 48;
const BOUNDED_SEQUENCE: u8 = 96;
const UNBOUNDED_SEQUENCE: u8 = 144;

/// `pkg/Type` or `pkg/msg/Type` as `pkg/msg/Type`.
fn full_name(name: &str) -> String {
    match name.split('/').collect::<Vec<_>>()[..] {
        [pkg, ty] => format!("{pkg}/msg/{ty}"),
        _ => name.to_string(),
    }
}

/// One field as the type description has it: `(name, type_id, capacity,
/// string_capacity, nested_type_name)`.
type FieldDescription = (String, u8, u64, u64, String);

fn describe_field(type_name: &str, field: &definition::Field) -> Result<FieldDescription, DefinitionError> {
    let (name, ty) = (field.name.as_str(), field.ty.as_str());
    let syntax = || DefinitionError::Syntax {
        type_name: type_name.to_string(),
        line: field.line,
        text: format!("{ty} {name}"),
    };
    let number = |s: &str| s.trim().parse::<u64>().map_err(|_| syntax());
    let (base, (offset, capacity)) = match ty.split_once('[') {
        None => (ty, (0, 0)),
        Some((base, rest)) => {
            let inner = rest.strip_suffix(']').ok_or_else(syntax)?;
            let array = if inner.is_empty() {
                (UNBOUNDED_SEQUENCE, 0)
            } else if let Some(bound) = inner.strip_prefix("<=") {
                (BOUNDED_SEQUENCE, number(bound)?)
            } else {
                (FIXED_ARRAY, number(inner)?)
            };
            (base, array)
        }
    };
    let (id, string_capacity, nested) = if let Some(bound) = base.strip_prefix("wstring<=") {
        (BOUNDED_WSTRING, number(bound)?, String::new())
    } else if let Some(bound) = base.strip_prefix("string<=") {
        (BOUNDED_STRING, number(bound)?, String::new())
    } else if let Some(id) = primitive_id(base) {
        (id, 0, String::new())
    } else if base.contains('/') {
        (NESTED_TYPE, 0, full_name(base))
    } else {
        return Err(syntax());
    };
    Ok((name.to_string(), id + offset, capacity, string_capacity, nested))
}

/// The fields of a type, in order, for its definition's name.
type Definitions<'a> = &'a dyn Fn(&str) -> Result<Vec<definition::Field>, DefinitionError>;

/// The fields of `type_name` (ROS 2 gives a message without fields one
/// `uint8 structure_needs_at_least_one_member`).
fn describe(type_name: &str, definitions: Definitions) -> Result<Vec<FieldDescription>, DefinitionError> {
    let fields = definitions(type_name)?;
    if fields.is_empty() {
        let placeholder = definition::Field {
            ty: "uint8".to_string(),
            name: "structure_needs_at_least_one_member".to_string(),
            line: 0,
        };
        return describe_field(type_name, &placeholder).map(|f| vec![f]);
    }
    fields.iter().map(|f| describe_field(type_name, f)).collect()
}

/// `{"type_name": …, "fields": […]}` with Python's default separators.
fn individual_json(type_name: &str, fields: &[FieldDescription]) -> String {
    let fields: Vec<String> = fields
        .iter()
        .map(|(name, id, capacity, string_capacity, nested)| {
            format!(
                "{{\"name\": \"{name}\", \"type\": {{\"type_id\": {id}, \"capacity\": {capacity}, \
                 \"string_capacity\": {string_capacity}, \"nested_type_name\": \"{nested}\"}}}}"
            )
        })
        .collect();
    format!(
        "{{\"type_name\": \"{type_name}\", \"fields\": [{}]}}",
        fields.join(", ")
    )
}

/// The REP-2011 hash of message type `type_name` (`pkg/msg/Type`), e.g.
/// `RIHS01_df668c74…` for `std_msgs/msg/String`.
pub fn rihs01(type_name: &str) -> Result<String, DefinitionError> {
    rihs01_of(type_name, &|name| {
        definition::parse(name).map(|(fields, _constants)| fields)
    })
}

fn rihs01_of(type_name: &str, definitions: Definitions) -> Result<String, DefinitionError> {
    let top = full_name(type_name);
    let fields = describe(&top, definitions)?;
    let mut referenced = std::collections::BTreeMap::new();
    let mut pending: Vec<String> = fields.iter().map(|f| f.4.clone()).filter(|n| !n.is_empty()).collect();
    while let Some(name) = pending.pop() {
        if name == top || referenced.contains_key(&name) {
            continue;
        }
        let nested = describe(&name, definitions)?;
        pending.extend(nested.iter().map(|f| f.4.clone()).filter(|n| !n.is_empty()));
        referenced.insert(name, nested);
    }
    let referenced: Vec<String> = referenced.iter().map(|(name, f)| individual_json(name, f)).collect();
    let json = format!(
        "{{\"type_description\": {}, \"referenced_type_descriptions\": [{}]}}",
        individual_json(&top, &fields),
        referenced.join(", ")
    );
    let digest = Sha256::digest(json.as_bytes());
    let hex: String = digest.iter().map(|b| format!("{b:02x}")).collect();
    Ok(format!("RIHS01_{hex}"))
}

/// The USER_DATA value a ROS 2 (Jazzy and later) endpoint of `type_name`
/// carries: `typehash=RIHS01_…;` (`rmw_dds_common`).
pub fn user_data(type_name: &str) -> Result<String, DefinitionError> {
    Ok(format!("typehash={};", rihs01(type_name)?))
}

/// Hashes of the types ros2-client publishes for every node (`/rosout`,
/// `/parameter_events`) whose definitions toddler does not embed, as ROS 2
/// Jazzy has them; the interop test checks both against rosbags.
const ROS2_CLIENT_TYPES: [(&str, &str); 2] = [
    (
        "rcl_interfaces/msg/Log",
        "RIHS01_e28ce254ca8abc06abf92773b74602cdbf116ed34fbaf294fb9f81da9f318eac",
    ),
    (
        "rcl_interfaces/msg/ParameterEvent",
        "RIHS01_043e627780fcad87a22d225bc2a037361dba713fca6a6b9f4b869a5aa0393204",
    ),
];

/// [`user_data`] for a DDS topic type name as ROS 2 writes it
/// (`sensor_msgs::msg::dds_::JointState_`): embedded message types and
/// ros2-client's `/rosout` and `/parameter_events` types; `None` for anything
/// else (services, `ros_discovery_info`).
pub fn user_data_for_dds_type(dds_type_name: &str) -> Option<String> {
    let (pkg, rest) = dds_type_name.split_once("::msg::dds_::")?;
    let name = format!("{pkg}/msg/{}", rest.strip_suffix('_')?);
    match ROS2_CLIENT_TYPES.iter().find(|(ty, _)| *ty == name) {
        Some((_, hash)) => Some(format!("typehash={hash};")),
        None => user_data(&name).ok(),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Hashes that ROS 2 Jazzy's own tools print (`ros2 topic info -v`)
    /// for standard types, so the canonical form here is the real one;
    /// every other type is checked against rosbags by the bag tests.
    #[test]
    fn standard_types_hash_as_ros2_does() {
        for (ty, hash) in [
            (
                "std_msgs/msg/String",
                "RIHS01_df668c740482bbd48fb39d76a70dfd4bd59db1288021743503259e948f6b1a18",
            ),
            (
                "std_msgs/msg/Header",
                "RIHS01_f49fb3ae2cf070f793645ff749683ac6b06203e41c891e17701b1cb597ce6a01",
            ),
            (
                "sensor_msgs/msg/JointState",
                "RIHS01_a13ee3a330e346c9d87b5aa18d24e11690752bd33a0350f11c5882bc9179260e",
            ),
            (
                "geometry_msgs/msg/Vector3",
                "RIHS01_cc12fe83e4c02719f1ce8070bfd14aecd40f75a96696a67a2a1f37f7dbb0765d",
            ),
        ] {
            assert_eq!(rihs01(ty).unwrap(), hash, "{ty}");
        }
    }

    /// Every kind of field, through the parser: the expected hash is what
    /// rosbags 0.11.9 (`Typestore.hash_rihs01`) gives for these definitions,
    /// with geometry_msgs/Point from its own Jazzy store.
    #[test]
    fn every_field_kind_hashes_as_rosbags_does() {
        let kinds = "string<=10 name\nint32[<=4] small\ngeometry_msgs/Point[2] corners\nbyte b\n\
                     Empty e\nfloat64[] xs\nbool flag\nstring<=5[3] tags  # bounded strings, fixed array\n";
        let definitions = |name: &str| -> Result<Vec<definition::Field>, DefinitionError> {
            match name {
                "test_msgs/msg/Kinds" => definition::parse_text(name, kinds).map(|(f, _)| f),
                "test_msgs/msg/Empty" => Ok(Vec::new()),
                other => definition::parse(other).map(|(f, _)| f),
            }
        };
        assert_eq!(
            rihs01_of("test_msgs/msg/Kinds", &definitions).unwrap(),
            "RIHS01_48ee380a1fee256b24e3299814daebc8c4093d80e9ced073451d5ca2541fd98a"
        );
        assert_eq!(
            rihs01_of("test_msgs/msg/Empty", &definitions).unwrap(),
            "RIHS01_6587ceacfdb97a895b60774d021011c64f8c7299f53322404af4036dec6142dc"
        );
    }

    /// Jazzy's std_msgs/msg/Char (`char data`) hashes as `uint8 data`.
    #[test]
    fn char_is_described_as_uint8() {
        let definitions = |name: &str| definition::parse_text(name, "char data").map(|(f, _)| f);
        assert_eq!(
            rihs01_of("std_msgs/msg/Char", &definitions).unwrap(),
            "RIHS01_3ad2d04dd29ba19d04b16659afa3ccaedd691914b02a64e82e252f2fa6a586a9"
        );
    }

    #[test]
    fn field_types_map_to_rep_2011_ids() {
        let field = |ty: &str| definition::Field {
            ty: ty.to_string(),
            name: "x".to_string(),
            line: 3,
        };
        let f = |ty: &str| describe_field("t/msg/T", &field(ty)).unwrap();
        assert_eq!(f("float64"), ("x".into(), 11, 0, 0, String::new()));
        assert_eq!(f("float64[9]"), ("x".into(), 11 + 48, 9, 0, String::new()));
        assert_eq!(f("string[]"), ("x".into(), 17 + 144, 0, 0, String::new()));
        assert_eq!(f("int32[<=4]"), ("x".into(), 6 + 96, 4, 0, String::new()));
        assert_eq!(f("string<=10"), ("x".into(), 21, 0, 10, String::new()));
        assert_eq!(
            f("geometry_msgs/Point[]"),
            ("x".into(), 1 + 144, 0, 0, "geometry_msgs/msg/Point".into())
        );
        assert!(describe_field("t/msg/T", &field("float64[")).is_err());
        assert!(describe_field("t/msg/T", &field("Unqualified")).is_err());
    }

    /// A field the hash cannot describe is reported at its line.
    #[test]
    fn a_malformed_field_is_reported_at_its_line() {
        let definitions =
            |name: &str| definition::parse_text(name, "# header\nfloat64 ok\nint32[<=x] bad\n").map(|(f, _)| f);
        let err = rihs01_of("t/msg/T", &definitions).unwrap_err();
        assert!(matches!(err, DefinitionError::Syntax { line: 3, .. }), "{err:?}");
        assert!(err.to_string().contains("line 3"), "{err}");
    }

    #[test]
    fn unknown_type_is_an_error() {
        assert!(matches!(
            rihs01("toddler_msgs/msg/Nope"),
            Err(DefinitionError::Unknown(_))
        ));
    }

    #[test]
    fn dds_type_names_map_to_messages_only() {
        assert_eq!(
            user_data_for_dds_type("sensor_msgs::msg::dds_::JointState_"),
            user_data("sensor_msgs/msg/JointState").ok()
        );
        assert!(user_data_for_dds_type("toddler_msgs::msg::dds_::StepReward_").is_some());
        assert_eq!(
            user_data_for_dds_type("rcl_interfaces::msg::dds_::Log_").unwrap(),
            "typehash=RIHS01_e28ce254ca8abc06abf92773b74602cdbf116ed34fbaf294fb9f81da9f318eac;"
        );
        assert_eq!(user_data_for_dds_type("toddler_msgs::srv::dds_::Reset_Request_"), None);
        assert_eq!(
            user_data_for_dds_type("rmw_dds_common::msg::dds_::ParticipantEntitiesInfo_"),
            None
        );
        assert_eq!(user_data_for_dds_type("sensor_msgs::msg::dds_::JointState"), None);
    }

    #[test]
    fn user_data_is_rmw_dds_common_form() {
        let ud = user_data("std_msgs/msg/String").unwrap();
        assert_eq!(ud.len(), "typehash=RIHS01_;".len() + 64);
        assert!(ud.starts_with("typehash=RIHS01_") && ud.ends_with(';'));
    }
}
