//! The standard ROS 2 messages toddler uses, mirroring the definitions in
//! `msgs/ros/<pkg>/msg/*.msg` (copied from the ROS 2 Jazzy interfaces).

use crate::message::ros_message;

ros_message! {
    /// builtin_interfaces/Time. toddler stamps everything with simulated time.
    #[derive(Copy, Eq, Hash, PartialOrd, Ord)]
    "builtin_interfaces/msg/Time" => pub struct Time { pub sec: i32, pub nanosec: u32 }
}

impl Time {
    pub fn from_nanos(ns: u64) -> Self {
        Time {
            sec: (ns / 1_000_000_000) as i32,
            nanosec: (ns % 1_000_000_000) as u32,
        }
    }
    /// Nanoseconds since the epoch; negative times are not used by toddler.
    pub fn as_nanos(&self) -> u64 {
        self.sec.max(0) as u64 * 1_000_000_000 + self.nanosec as u64
    }
    pub fn as_secs_f64(&self) -> f64 {
        self.as_nanos() as f64 * 1e-9
    }
}

ros_message! {
    "std_msgs/msg/Header" => pub struct Header { pub stamp: Time, pub frame_id: String }
}

impl Header {
    pub fn new(stamp: Time, frame_id: &str) -> Self {
        Header {
            stamp,
            frame_id: frame_id.to_string(),
        }
    }
}

ros_message! {
    /// std_msgs/String (the URDF on `robot_description`).
    "std_msgs/msg/String" => pub struct StringMsg { pub data: String }
}

ros_message! {
    "sensor_msgs/msg/JointState" => pub struct JointState {
        pub header: Header,
        pub name: Vec<String>,
        pub position: Vec<f64>,
        pub velocity: Vec<f64>,
        pub effort: Vec<f64>,
    }
}

ros_message! {
    "geometry_msgs/msg/Vector3" => pub struct Vector3 { pub x: f64, pub y: f64, pub z: f64 }
}

ros_message! {
    "geometry_msgs/msg/Point" => pub struct Point { pub x: f64, pub y: f64, pub z: f64 }
}

ros_message! {
    /// Note: `Default` is the all-zero quaternion; use [`Quaternion::identity`].
    "geometry_msgs/msg/Quaternion" => pub struct Quaternion { pub x: f64, pub y: f64, pub z: f64, pub w: f64 }
}

impl Quaternion {
    pub fn identity() -> Self {
        Quaternion {
            x: 0.0,
            y: 0.0,
            z: 0.0,
            w: 1.0,
        }
    }
}

ros_message! {
    "geometry_msgs/msg/Pose" => pub struct Pose { pub position: Point, pub orientation: Quaternion }
}

ros_message! {
    "geometry_msgs/msg/Transform" => pub struct Transform { pub translation: Vector3, pub rotation: Quaternion }
}

ros_message! {
    "geometry_msgs/msg/TransformStamped" => pub struct TransformStamped {
        pub header: Header,
        pub child_frame_id: String,
        pub transform: Transform,
    }
}

ros_message! {
    "tf2_msgs/msg/TFMessage" => pub struct TFMessage { pub transforms: Vec<TransformStamped> }
}

ros_message! {
    "rosgraph_msgs/msg/Clock" => pub struct Clock { pub clock: Time }
}

ros_message! {
    /// sensor_msgs/Imu. A covariance whose element 0 is -1 means "not provided".
    "sensor_msgs/msg/Imu" => pub struct Imu {
        pub header: Header,
        pub orientation: Quaternion,
        pub orientation_covariance: [f64; 9],
        pub angular_velocity: Vector3,
        pub angular_velocity_covariance: [f64; 9],
        pub linear_acceleration: Vector3,
        pub linear_acceleration_covariance: [f64; 9],
    }
}
