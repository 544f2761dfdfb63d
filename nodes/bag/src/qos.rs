//! The `offered_qos_profiles` channel metadata of rosbag2.

/// The QoS a topic's publisher offers, as a recording describes it.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct OfferedQos {
    pub reliable: bool,
    pub transient_local: bool,
    /// Keep-last depth.
    pub depth: u32,
}

impl OfferedQos {
    /// The toddler nodes' writer profiles (`toddler_kit::qos`), as a recording
    /// states them; the supervisor's tests check the two agree.
    /// `sensor()`: reliable, volatile, keep last 10.
    pub const SENSOR: OfferedQos = OfferedQos::new(true, false, 10);
    /// `command()`: reliable, volatile, keep last 10.
    pub const COMMAND: OfferedQos = OfferedQos::new(true, false, 10);
    /// `clock()`: reliable, volatile, keep last 1.
    pub const CLOCK: OfferedQos = OfferedQos::new(true, false, 1);
    /// `latched()`: reliable, transient local, keep last 1.
    pub const LATCHED: OfferedQos = OfferedQos::new(true, true, 1);
    /// `event()`: reliable, transient local, keep last 10.
    pub const EVENT: OfferedQos = OfferedQos::new(true, true, 10);

    pub const fn new(reliable: bool, transient_local: bool, depth: u32) -> Self {
        OfferedQos {
            reliable,
            transient_local,
            depth,
        }
    }

    /// rosbag2's YAML list, integer form (QoS metadata version 8): history 1 =
    /// keep last, reliability 1/2 = reliable/best effort, durability 1/2 =
    /// transient local/volatile, liveliness 1 = automatic; the largest
    /// durations mean "infinite". `ros2 bag play` uses it to re-offer the
    /// same QoS, so `robot_description` stays latched on replay.
    pub fn to_yaml(&self) -> String {
        let infinite = "\n    sec: 2147483647\n    nsec: 4294967295";
        format!(
            "- history: 1\n  depth: {}\n  reliability: {}\n  durability: {}\n  deadline:{infinite}\n  lifespan:{infinite}\n  liveliness: 1\n  liveliness_lease_duration:{infinite}\n  avoid_ros_namespace_conventions: false\n",
            self.depth,
            if self.reliable { 1 } else { 2 },
            if self.transient_local { 1 } else { 2 },
        )
    }
}
