//! The named QoS profiles, one per kind of topic. Every toddler topic uses
//! one of these; SPEC section 9's table names the profile per topic.
//!
//! | profile | reliability | durability | history | used for |
//! |---|---|---|---|---|
//! | [`sensor`] | reliable | volatile | keep last 10 | `joint_states`, `imu`, `foot_pressure`, `ground_truth`, `cpg_state`, `tf` |
//! | [`command`] | reliable | volatile | keep last 10 | the lockstep's answers: `joint_commands`, `reward` |
//! | [`clock`] | reliable | volatile | keep last 1 | `clock` publisher and the recorder (only the newest time matters) |
//! | [`lockstep_input`] | best effort | volatile | keep last 10 | the readers of the lockstep: learner and indicator of the samples they answer, nao_sim of the answers (best effort as ROS's `SensorDataQoS`, which keeps 5) |
//! | [`clock_subscription`] | best effort | volatile | keep last 1 | a `use_sim_time` node's `/clock` subscription (rclcpp's `ClockQoS`) |
//! | [`latched`] | reliable | transient local | keep last 1 | `robot_description`, `tf_static` |
//! | [`event`] | reliable | transient local | keep last 10 | `episode`, `episode_summary`, `policy` |
//! | [`service`] | reliable | volatile | keep last 10 | request/reply topics of services (the rmw default) |
//! | [`rosout`] | reliable (never waits) | transient local | keep last 1000, lifespan 10 s | every node's `/rosout` writer (rcl's `rcl_qos_profile_rosout_default`) |
//!
//! Why these choices:
//! - Every writer, the recorder and the episode-level readers are **reliable**: lockstep must not lose a step to a dropped
//!   datagram, and a Cyclone/rclcpp reader that asks for reliable would not
//!   match a best-effort writer. (Beware: ros2-client's
//!   `QosProfile::subscription_default()` is best-effort depth 1.)
//! - `WhenFull::Block` (but [`rosout`], where a log line fails rather than
//!   wait): a lockstep publisher has at most a few samples in flight, so
//!   blocking never lasts; failing instead would lose a step.
//! - Keep-last rather than keep-all: in lockstep only one sample per topic is
//!   outstanding. Depth 10 leaves room for re-sends.
//! - `latched` is depth 1 as in ROS 2 (`tf_static`, `robot_description`).
//!   `event` keeps 10 so that an episode END followed at once by the next START
//!   cannot overwrite each other before a live reader has them; a late joiner
//!   gets the last 10 acknowledged events plus any not yet acknowledged (up to
//!   16 more: RustDDS patch 1 asks for acknowledgements every 16 samples) and
//!   must take the newest.
//! - Publisher and subscriber use the same profile, so a transient-local
//!   reader always finds a transient-local writer.

use std::time::Duration;

use ros2_client::QosProfile;
use ros2_client::qos::{Durability, History, WhenFull};

const fn reliable(durability: Durability, depth: usize) -> QosProfile {
    QosProfile::publisher_default()
        .reliability_reliable(WhenFull::Block)
        .durability(durability)
        .history(History::KeepLast { depth })
}

/// Periodic state streams (one sample per control step).
pub const fn sensor() -> QosProfile {
    reliable(Durability::Volatile, 10)
}

/// Commands and lockstep answers.
pub const fn command() -> QosProfile {
    reliable(Durability::Volatile, 10)
}

/// `/clock` (rosgraph_msgs/msg/Clock).
pub const fn clock() -> QosProfile {
    reliable(Durability::Volatile, 1)
}

/// The lockstep's readers: the learner's and the indicator's of the samples
/// they answer, nao_sim's of the answers. Best effort as ROS's `SensorDataQoS`,
/// but keep last 10 (it keeps 5; the lockstep's re-sends need room); they match the reliable writers. The lockstep re-sends
/// an unanswered sample itself (docs/protocol.md), so an acknowledgement per
/// sample would only add a datagram per reader and step on the critical path.
pub const fn lockstep_input() -> QosProfile {
    QosProfile::publisher_default()
        .reliability_best_effort()
        .durability(Durability::Volatile)
        .history(History::KeepLast { depth: 10 })
}

/// A `use_sim_time` node's `/clock` subscription: rclcpp's `ClockQoS`
/// (best effort, keep last 1). A lost tick is harmless, and a best-effort
/// reader costs the publisher no acknowledgement per step.
pub const fn clock_subscription() -> QosProfile {
    QosProfile::publisher_default()
        .reliability_best_effort()
        .durability(Durability::Volatile)
        .history(History::KeepLast { depth: 1 })
}

/// Latched state that a late joiner needs once (URDF, static transforms).
pub const fn latched() -> QosProfile {
    reliable(Durability::TransientLocal, 1)
}

/// Rare lifecycle events that a late joiner must still learn about.
pub const fn event() -> QosProfile {
    reliable(Durability::TransientLocal, 10)
}

/// Service request and reply topics.
pub const fn service() -> QosProfile {
    reliable(Durability::Volatile, 10)
}

/// A node's `/rosout` writer: rcl's `rcl_qos_profile_rosout_default`, so a
/// console that joins late with that profile (`ros2 topic echo
/// --qos-reliability reliable --qos-durability transient_local --qos-depth
/// 1000 /rosout`) gets the node's records of the last 10 s, as from an rclcpp
/// node, not only its last one (ros2-client's
/// own rosout writer keeps 1). A log line never waits for a slow reader: with
/// the window full it is dropped.
pub const fn rosout() -> QosProfile {
    QosProfile::publisher_default()
        .reliability_reliable(WhenFull::Fail)
        .durability(Durability::TransientLocal)
        .history(History::KeepLast { depth: 1000 })
        .lifespan(Some(Duration::from_secs(10)))
}
