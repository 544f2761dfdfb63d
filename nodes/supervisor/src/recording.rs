//! What the recorder writes: the topics of an episode, their types and QoS,
//! the log time of a serialised sample (its header stamp, i.e. simulated
//! time), which copies of a re-sent sample to keep, and in which order.

use std::collections::HashMap;

use toddler_bag::OfferedQos;

/// How a topic is recorded.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Kind {
    /// One sample per control step, stamped with the step's simulated time;
    /// re-sends repeat a stamp and are recorded once.
    PerStep,
    /// Episode-level messages (events, summaries, updates): every sample.
    Event,
    /// Latched state (URDF, static transforms): the newest copy is written
    /// at the start of every episode file, so each file opens on its own.
    Latched,
}

/// One recorded topic.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct TopicSpec {
    /// The name as the nodes use it: relative (a namespace moves it), but
    /// `/clock`, which is global in ROS.
    pub name: &'static str,
    pub type_name: &'static str,
    pub qos: OfferedQos,
    pub kind: Kind,
}

/// Every topic of an episode (docs/protocol.md). `rosout` is left out: its
/// records depend on wall-clock events (re-send notices, timings; nao_sim's
/// carry wall-clock stamps), which would make two runs with the same seed
/// record different bytes.
pub const TOPICS: &[TopicSpec] = &[
    TopicSpec {
        name: "/clock",
        type_name: "rosgraph_msgs/msg/Clock",
        qos: OfferedQos::CLOCK,
        kind: Kind::PerStep,
    },
    TopicSpec {
        name: "joint_states",
        type_name: "sensor_msgs/msg/JointState",
        qos: OfferedQos::SENSOR,
        kind: Kind::PerStep,
    },
    TopicSpec {
        name: "imu",
        type_name: "sensor_msgs/msg/Imu",
        qos: OfferedQos::SENSOR,
        kind: Kind::PerStep,
    },
    TopicSpec {
        name: "foot_pressure",
        type_name: "toddler_msgs/msg/FootPressure",
        qos: OfferedQos::SENSOR,
        kind: Kind::PerStep,
    },
    TopicSpec {
        name: "ground_truth",
        type_name: "toddler_msgs/msg/GroundTruth",
        qos: OfferedQos::SENSOR,
        kind: Kind::PerStep,
    },
    TopicSpec {
        name: "tf",
        type_name: "tf2_msgs/msg/TFMessage",
        qos: OfferedQos::SENSOR,
        kind: Kind::PerStep,
    },
    TopicSpec {
        name: "joint_commands",
        type_name: "sensor_msgs/msg/JointState",
        qos: OfferedQos::SENSOR,
        kind: Kind::PerStep,
    },
    TopicSpec {
        name: "cpg_state",
        type_name: "toddler_msgs/msg/CpgState",
        qos: OfferedQos::SENSOR,
        kind: Kind::PerStep,
    },
    TopicSpec {
        name: "reward",
        type_name: "toddler_msgs/msg/StepReward",
        qos: OfferedQos::SENSOR,
        kind: Kind::PerStep,
    },
    TopicSpec {
        name: "sim_status",
        type_name: "toddler_msgs/msg/SimStatus",
        qos: OfferedQos::SENSOR,
        kind: Kind::PerStep,
    },
    TopicSpec {
        name: "episode",
        type_name: "toddler_msgs/msg/EpisodeEvent",
        qos: OfferedQos::EVENT,
        kind: Kind::Event,
    },
    TopicSpec {
        name: "episode_summary",
        type_name: "toddler_msgs/msg/EpisodeSummary",
        qos: OfferedQos::EVENT,
        kind: Kind::Event,
    },
    TopicSpec {
        name: "policy",
        type_name: "toddler_msgs/msg/PolicyUpdate",
        qos: OfferedQos::EVENT,
        kind: Kind::Event,
    },
    TopicSpec {
        name: "robot_description",
        type_name: "std_msgs/msg/String",
        qos: OfferedQos::LATCHED,
        kind: Kind::Latched,
    },
    TopicSpec {
        name: "tf_static",
        type_name: "tf2_msgs/msg/TFMessage",
        qos: OfferedQos::LATCHED,
        kind: Kind::Latched,
    },
];

/// The stamp (ns) a serialised sample carries: `header.stamp` for messages
/// that start with a std_msgs/Header, the time itself for a Clock, and the
/// first transform's stamp for a TFMessage. `None` for messages without one
/// (std_msgs/String) or a payload too short to hold it.
pub fn stamp_ns(type_name: &str, cdr: &[u8]) -> Option<u64> {
    // After the 4-byte encapsulation header, a Time is (i32 sec, u32 nanosec).
    let at = |off: usize| -> Option<u64> {
        let sec = i32::from_le_bytes(cdr.get(off..off + 4)?.try_into().ok()?);
        let nsec = u32::from_le_bytes(cdr.get(off + 4..off + 8)?.try_into().ok()?);
        Some(sec.max(0) as u64 * 1_000_000_000 + nsec as u64)
    };
    match type_name {
        "std_msgs/msg/String" => None,
        "rosgraph_msgs/msg/Clock" => at(4),
        // u32 transform count, then the first TransformStamped's header.
        "tf2_msgs/msg/TFMessage" => {
            let n = u32::from_le_bytes(cdr.get(4..8)?.try_into().ok()?);
            if n == 0 { None } else { at(8) }
        }
        _ => at(4),
    }
}

impl TopicSpec {
    /// Whether the topic has a sample at every control step (`sim_status`,
    /// a per-step topic too, comes every 100 steps).
    pub fn every_step(&self) -> bool {
        self.kind == Kind::PerStep && self.name != "sim_status"
    }
}

/// Keeps the first copy of every (topic, stamp) of the per-step topics.
#[derive(Debug, Default)]
pub struct Dedup {
    last: HashMap<&'static str, u64>,
}

impl Dedup {
    /// True when a per-step sample with this stamp is new: stamps only grow
    /// within an episode, so anything at or before the newest one is a
    /// re-send or a late copy.
    pub fn is_new(&mut self, topic: &'static str, stamp: u64) -> bool {
        match self.last.get(topic) {
            Some(&last) if stamp <= last => false,
            _ => {
                self.last.insert(topic, stamp);
                true
            }
        }
    }

    /// The newest stamp recorded on `topic`.
    pub fn newest(&self, topic: &str) -> Option<u64> {
        self.last.get(topic).copied()
    }

    /// The time every topic with a sample at each step has reached: the
    /// oldest of their newest stamps (`None` before each has one).
    pub fn all_reached(&self) -> Option<u64> {
        TOPICS
            .iter()
            .filter(|t| t.every_step())
            .map(|t| self.newest(t.name))
            .min()
            .flatten()
    }

    pub fn clear(&mut self) {
        self.last.clear();
    }
}

/// A sample held for the bag.
#[derive(Debug, Clone, PartialEq)]
pub struct Held {
    pub log_time: u64,
    /// The supervisor's own `episode` events first, then the order of
    /// [`TOPICS`], among samples of one log time.
    rank: usize,
    arrival: u64,
    pub spec: TopicSpec,
    pub topic: String,
    pub bytes: Vec<u8>,
}

/// Holds the recorded samples until none logged earlier can still arrive,
/// then hands them out in (log time, topic, arrival) order. Written as they
/// are drained, a bag's bytes would depend on when the recorder happened to
/// read each reader (message order, sequence numbers, chunk boundaries);
/// so ordered, two runs with the same seed write identical files.
#[derive(Debug, Default)]
pub struct Reorder {
    held: Vec<Held>,
    arrivals: u64,
}

impl Reorder {
    pub fn push(&mut self, spec: TopicSpec, topic: String, log_time: u64, bytes: Vec<u8>) {
        let rank = match spec.name {
            "episode" => 0,
            name => 1 + TOPICS.iter().position(|t| t.name == name).unwrap_or(TOPICS.len()),
        };
        self.arrivals += 1;
        self.held.push(Held {
            log_time,
            rank,
            arrival: self.arrivals,
            spec,
            topic,
            bytes,
        });
    }

    /// The samples logged before `time`, in order; later ones stay held.
    pub fn release_before(&mut self, time: u64) -> Vec<Held> {
        let (mut out, keep): (Vec<Held>, Vec<Held>) = self.held.drain(..).partition(|h| h.log_time < time);
        self.held = keep;
        out.sort_by_key(|h| (h.log_time, h.rank, h.arrival));
        out
    }

    /// Every held sample, in order (the bag is being finished).
    pub fn release_all(&mut self) -> Vec<Held> {
        self.release_before(u64::MAX)
    }

    pub fn is_empty(&self) -> bool {
        self.held.is_empty()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use ros2_client::QosProfile;
    use ros2_client::qos::{Durability, History, Reliability};
    use toddler_kit::qos;

    fn offered(p: QosProfile) -> OfferedQos {
        let depth = match p.history {
            History::KeepLast { depth } => depth as u32,
            History::KeepAll => 0,
        };
        OfferedQos::new(
            matches!(p.reliability, Reliability::Reliable { .. }),
            p.durability == Durability::TransientLocal,
            depth,
        )
    }

    /// The bags state the QoS the nodes' writers really offer.
    #[test]
    fn recorded_qos_is_the_kit_profiles() {
        assert_eq!(offered(qos::sensor()), OfferedQos::SENSOR);
        assert_eq!(offered(qos::command()), OfferedQos::COMMAND);
        assert_eq!(offered(qos::clock()), OfferedQos::CLOCK);
        assert_eq!(offered(qos::latched()), OfferedQos::LATCHED);
        assert_eq!(offered(qos::event()), OfferedQos::EVENT);
    }

    fn spec(name: &str) -> TopicSpec {
        *TOPICS.iter().find(|t| t.name == name).unwrap()
    }

    /// Samples come out by log time, then the supervisor's events, then in
    /// topic order, then as they arrived, whatever order they were drained in;
    /// a sample logged at or after the release time is held.
    #[test]
    fn held_samples_come_out_in_log_time_and_topic_order() {
        let mut r = Reorder::default();
        let push = |r: &mut Reorder, name: &str, t: u64, b: u8| r.push(spec(name), name.to_string(), t, vec![b]);
        push(&mut r, "reward", 20, 1);
        push(&mut r, "imu", 20, 2);
        push(&mut r, "joint_states", 10, 3);
        push(&mut r, "episode", 20, 4);
        push(&mut r, "policy", 10, 5);
        push(&mut r, "policy", 10, 6);
        push(&mut r, "imu", 30, 7);
        let order = |v: Vec<Held>| v.iter().map(|h| h.bytes[0]).collect::<Vec<u8>>();
        assert_eq!(order(r.release_before(30)), [3, 5, 6, 4, 2, 1]);
        assert!(!r.is_empty(), "t = 30 is held");
        assert_eq!(order(r.release_before(30)), Vec::<u8>::new());
        assert_eq!(order(r.release_all()), [7]);
        assert!(r.is_empty());
    }

    #[test]
    fn all_reached_is_the_oldest_newest_stamp_of_the_every_step_topics() {
        let mut d = Dedup::default();
        let every: Vec<&str> = TOPICS.iter().filter(|t| t.every_step()).map(|t| t.name).collect();
        assert!(every.contains(&"reward") && !every.contains(&"sim_status"), "{every:?}");
        for (i, name) in every.iter().enumerate() {
            assert_eq!(d.all_reached(), None, "before {name}");
            assert!(d.is_new(name, 100 + i as u64));
        }
        assert_eq!(d.all_reached(), Some(100));
        assert!(d.is_new("sim_status", 1), "sim_status does not hold the others back");
        assert_eq!(d.all_reached(), Some(100));
    }
}
