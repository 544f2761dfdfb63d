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

pub use message::{RosMessage, RosType};
pub use toddler::*;

/// Every message type defined in this crate, as `pkg/msg/Type`, with its
/// field list as Rust sees it: for tests and tools that walk all types.
pub fn all_types() -> Vec<(&'static str, Vec<(&'static str, String)>)> {
    macro_rules! list { ($($t:ty),* $(,)?) => { vec![$((<$t>::TYPE_NAME, <$t>::fields())),*] } }
    use ros::*;
    list![
        Time, Header, StringMsg, JointState, Imu, Vector3, Quaternion, Point, Pose, Transform,
        TransformStamped, TFMessage, Clock, FootPressure, GroundTruth, StepReward, EpisodeSummary,
        CpgState, EpisodeEvent, PolicyUpdate, SimStatus, ResetRequest, ResetResponse,
    ]
}
