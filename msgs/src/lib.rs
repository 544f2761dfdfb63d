//! Rust types of the `toddler_msgs` ROS 2 interface package and of every
//! standard ROS 2 message toddler uses.
//!
//! The `.msg`/`.srv` files in this package are the single source of truth:
//! they are embedded at build time ([`definition`]), the ros2msg schema text
//! written into MCAP files is generated from them ([`definition::schema_text`]),
//! and a test checks every Rust struct against its file field by field, since
//! CDR is positional and a swapped field would corrupt silently.

pub mod cdr;
pub mod definition;
mod message;
pub mod ros;
mod toddler;
pub mod type_hash;

pub use message::{RosMessage, RosType};
pub use toddler::*;

/// Calls `$m!` with every topic message type of this crate, followed by
/// `$extra` types if given (one list for all per-type dispatch; the interop
/// peer publishes each of these on a topic).
#[macro_export]
macro_rules! with_topic_types {
    ($m:ident $(, $extra:ty)*) => {
        $m![
            $crate::ros::Time,
            $crate::ros::Header,
            $crate::ros::StringMsg,
            $crate::ros::JointState,
            $crate::ros::Imu,
            $crate::ros::Vector3,
            $crate::ros::Quaternion,
            $crate::ros::Point,
            $crate::ros::Pose,
            $crate::ros::Transform,
            $crate::ros::TransformStamped,
            $crate::ros::TFMessage,
            $crate::ros::Clock,
            $crate::FootPressure,
            $crate::GroundTruth,
            $crate::StepReward,
            $crate::EpisodeSummary,
            $crate::CpgState,
            $crate::EpisodeEvent,
            $crate::PolicyUpdate,
            $crate::SimStatus
            $(, $extra)*
        ]
    };
}

/// [`with_topic_types!`] plus the request and response types of the services.
macro_rules! with_all_types {
    ($m:ident) => {
        with_topic_types!($m, $crate::ResetRequest, $crate::ResetResponse)
    };
}

/// Every message type defined in this crate, as `pkg/msg/Type`, with its
/// field list as Rust sees it: for tests and tools that walk all types.
pub fn all_types() -> Vec<(&'static str, Vec<(&'static str, String)>)> {
    macro_rules! list { ($($t:ty),*) => { vec![$((<$t>::TYPE_NAME, <$t>::fields())),*] } }
    with_all_types!(list)
}

/// The length of the CDR message at the start of `payload` (encapsulation
/// header included), for a payload of type `type_name` (`pkg/msg/Type`).
/// DDS transports may pad a payload to a multiple of 4 bytes; this tells the
/// message from the padding without re-encoding anything.
pub fn cdr_message_len(type_name: &str, payload: &[u8]) -> Result<usize, cdr::CdrError> {
    macro_rules! dispatch {
        ($($t:ty),*) => {
            $(if type_name == <$t>::TYPE_NAME { return cdr::message_len::<$t>(payload); })*
        };
    }
    with_all_types!(dispatch);
    Err(cdr::CdrError::UnknownType(type_name.to_string()))
}
