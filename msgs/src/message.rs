//! The traits that tie a Rust struct to its ROS 2 interface definition.

use serde::{Serialize, de::DeserializeOwned};

/// The ROS 2 field type a Rust type stands for (`float64`, `string[]`,
/// `geometry_msgs/Point`, `float64[9]`, ...), as written in a `.msg` file.
pub trait RosType {
    fn ros_type() -> String;
}

macro_rules! primitive {
    ($($t:ty => $name:literal),* $(,)?) => { $(impl RosType for $t { fn ros_type() -> String { $name.into() } })* };
}
primitive!(bool => "bool", u8 => "uint8", i8 => "int8", u16 => "uint16", i16 => "int16", u32 => "uint32",
    i32 => "int32", u64 => "uint64", i64 => "int64", f32 => "float32", f64 => "float64", String => "string");

impl<T: RosType> RosType for Vec<T> {
    fn ros_type() -> String {
        format!("{}[]", T::ros_type())
    }
}

impl<T: RosType, const N: usize> RosType for [T; N] {
    fn ros_type() -> String {
        format!("{}[{N}]", T::ros_type())
    }
}

/// A ROS 2 message: its full type name and its fields in wire order.
pub trait RosMessage: Serialize + DeserializeOwned + RosType {
    /// `pkg/msg/Type` (or `pkg/srv/Type_Request`), the name MCAP schemas use.
    const TYPE_NAME: &'static str;
    /// Field names and ROS types in declaration (= CDR wire) order.
    fn fields() -> Vec<(&'static str, String)>;
    /// `(package, type)`, e.g. `("sensor_msgs", "JointState")`, for DDS topic types.
    fn package_and_name() -> (&'static str, &'static str) {
        let (pkg, rest) = Self::TYPE_NAME.split_once('/').expect("TYPE_NAME is pkg/kind/Type");
        (pkg, rest.rsplit('/').next().expect("TYPE_NAME is pkg/kind/Type"))
    }
}

/// Declares a message struct in `.msg` field order and implements
/// [`RosMessage`], [`RosType`] and ros2-client's `Message` for it.
macro_rules! ros_message {
    ($(#[$meta:meta])* $type_name:literal => pub struct $name:ident { $($(#[$fmeta:meta])* pub $field:ident : $fty:ty),* $(,)? }) => {
        $(#[$meta])*
        #[derive(Debug, Clone, PartialEq, Default, serde::Serialize, serde::Deserialize)]
        pub struct $name { $($(#[$fmeta])* pub $field: $fty),* }

        impl $crate::RosMessage for $name {
            const TYPE_NAME: &'static str = $type_name;
            fn fields() -> Vec<(&'static str, String)> {
                vec![$((stringify!($field), <$fty as $crate::RosType>::ros_type())),*]
            }
        }

        impl $crate::RosType for $name {
            /// `pkg/Type`, as a field of another message names it.
            fn ros_type() -> String {
                let (pkg, name) = <$name as $crate::RosMessage>::package_and_name();
                format!("{pkg}/{name}")
            }
        }

        impl ros2_client::Message for $name {}
    };
}
pub(crate) use ros_message;
