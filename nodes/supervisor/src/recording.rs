//! What the recorder writes: the topics of an episode, their types and QoS,
//! the log time of a serialised sample (its header stamp, i.e. simulated
//! time), which copies of a re-sent sample to keep, and in which order.

use std::collections::{HashMap, HashSet};

use toddler_bag::OfferedQos;
use toddler_msgs::cdr::from_cdr;
use toddler_msgs::ros::TFMessage;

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

/// A finished episode's file name in the run directory.
pub fn bag_name(episode: u32) -> String {
    format!("episode_{episode:04}.mcap")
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
        qos: OfferedQos::COMMAND,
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
        qos: OfferedQos::COMMAND,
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

/// Whether a serialised `tf_static` (tf2_msgs/msg/TFMessage) holds
/// world → ground at `slope`: nao_sim's ground frame, a rotation about y by
/// −slope (+x uphill). A viewer's grid on that frame lies on the ground.
pub fn shows_ground_at(tf_static: &[u8], slope: f64) -> bool {
    let Ok(tf) = from_cdr::<TFMessage>(tf_static) else {
        return false;
    };
    let half = -slope / 2.0;
    tf.transforms.iter().any(|t| {
        let q = &t.transform.rotation;
        t.header.frame_id == "world"
            && t.child_frame_id == "ground"
            && (q.y - half.sin()).abs() < 1e-12
            && (q.w - half.cos()).abs() < 1e-12
            && q.x == 0.0
            && q.z == 0.0
    })
}

impl TopicSpec {
    /// Whether the topic has a sample at every control step (`sim_status`,
    /// a per-step topic too, comes every 100 steps).
    pub fn every_step(&self) -> bool {
        self.kind == Kind::PerStep && self.name != "sim_status"
    }
}

/// Keeps the first copy of every (topic, stamp) of the per-step topics of
/// the episode under way, and counts them.
#[derive(Debug, Default)]
pub struct Dedup {
    /// The episode's first stamp: each topic starts there.
    start: u64,
    /// Per topic: the newest stamp kept, and how many were kept.
    last: HashMap<&'static str, (u64, u64)>,
    /// The event samples taken in this attempt, as received.
    events: HashSet<(&'static str, Vec<u8>)>,
}

impl Dedup {
    /// True when a per-step sample with this stamp is this episode's and new.
    /// Stamps only grow within an episode, so anything at or before the
    /// newest one is a re-send or a late copy; and a topic starts at the
    /// episode's first step. A retry keeps its episode's stamps, so without
    /// that a late sample of the aborted attempt (from a node stopped and
    /// continued) would pass for the newest and every step of the retry up to
    /// it would be dropped as a copy.
    pub fn is_new(&mut self, topic: &'static str, stamp: u64) -> bool {
        match self.last.get_mut(topic) {
            Some((last, _)) if stamp <= *last => false,
            Some((last, kept)) => {
                (*last, *kept) = (stamp, *kept + 1);
                true
            }
            None if stamp == self.start => {
                self.last.insert(topic, (stamp, 1));
                true
            }
            None => false,
        }
    }

    /// The newest stamp recorded on `topic`.
    pub fn newest(&self, topic: &str) -> Option<u64> {
        self.last.get(topic).map(|&(last, _)| last)
    }

    /// How many samples of `topic` were kept.
    pub fn kept(&self, topic: &str) -> u64 {
        self.last.get(topic).map_or(0, |&(_, kept)| kept)
    }

    /// The time every topic with a sample at each step has reached: the
    /// oldest of their newest stamps (`None` before each has one).
    pub fn all_reached(&self) -> Option<u64> {
        self.every_step_newest().min().flatten()
    }

    /// Before when every sample has arrived, so that the recorder may write
    /// it in order: `lag_ns` behind [`all_reached`](Self::all_reached), and
    /// not past the next `sim_status`, which comes about every
    /// `status_every_ns` of simulated time from the episode's first step
    /// (pass a little less, to absorb the stamps' rounding). Its writer is not
    /// one of the every-step topics', so a sample of it repaired late
    /// (after the recorder's socket overflowed) may come long after theirs;
    /// without its own bound it was written out of order. `None` for
    /// `status_every_ns`: nao_sim's period is not known, and only `lag_ns`
    /// bounds it.
    pub fn complete_before(&self, lag_ns: u64, status_every_ns: Option<u64>) -> Option<u64> {
        let reached = self.all_reached()?.saturating_sub(lag_ns);
        Some(match status_every_ns {
            Some(every) => {
                let due = self
                    .newest("sim_status")
                    .map_or(self.start, |t| t.saturating_add(every));
                reached.min(due)
            }
            None => reached,
        })
    }

    /// The time the fastest of those topics has reached.
    pub fn any_reached(&self) -> Option<u64> {
        self.every_step_newest().flatten().max()
    }

    fn every_step_newest(&self) -> impl Iterator<Item = Option<u64>> + '_ {
        TOPICS.iter().filter(|t| t.every_step()).map(|t| self.newest(t.name))
    }

    /// A new episode (or attempt) whose first step is stamped `start`.
    pub fn clear(&mut self, start: u64) {
        self.start = start;
        self.last.clear();
        self.events.clear();
    }

    /// True for an event sample not seen before in this attempt. One byte
    /// for byte equal to one already taken is the same event again: a
    /// durable topic gives a reader that joins late what its writer still
    /// holds, so the decision the learner repeats for a resumed run's first
    /// episode came twice when the run had stopped after that episode's end.
    pub fn is_new_event(&mut self, topic: &'static str, bytes: &[u8]) -> bool {
        self.events.insert((topic, bytes.to_vec()))
    }
}

/// A sample held for the bag.
#[derive(Debug)]
pub struct Held {
    pub log_time: u64,
    /// Among samples of one log time: the episode's START event first, then
    /// the order of [`TOPICS`] (`episode`, for its END, after the per-step
    /// topics).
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
///
/// A sample that comes after later ones were handed out (a late copy from
/// an aborted attempt, a repair after a loss) goes out with the next
/// release, out of order, and is counted: MCAP readers order by log time
/// anyway; only the files of two runs then differ.
#[derive(Debug, Default)]
pub struct Reorder {
    held: Vec<Held>,
    bytes: usize,
    arrivals: u64,
    /// Everything logged before this has been handed out.
    released_before: u64,
    late: u64,
}

impl Reorder {
    /// Holds a sample, ranked by its topic.
    pub fn push(&mut self, spec: TopicSpec, topic: String, log_time: u64, bytes: Vec<u8>) {
        let rank = 1 + TOPICS.iter().position(|t| t.name == spec.name).unwrap_or(TOPICS.len());
        self.hold(rank, spec, topic, log_time, bytes);
    }

    /// Holds a sample that goes before every other of its log time (the
    /// episode's START event).
    pub fn push_first(&mut self, spec: TopicSpec, topic: String, log_time: u64, bytes: Vec<u8>) {
        self.hold(0, spec, topic, log_time, bytes);
    }

    fn hold(&mut self, rank: usize, spec: TopicSpec, topic: String, log_time: u64, bytes: Vec<u8>) {
        if log_time < self.released_before {
            self.late += 1;
        }
        self.arrivals += 1;
        self.bytes += bytes.len();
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
        self.bytes = self.held.iter().map(|h| h.bytes.len()).sum();
        self.released_before = self.released_before.max(time);
        out.sort_by_key(|h| (h.log_time, h.rank, h.arrival));
        out
    }

    /// Every held sample, in order (the bag is being finished, or too much is
    /// held). Counts start again for the next bag.
    pub fn release_all(&mut self) -> Vec<Held> {
        let out = self.release_before(u64::MAX);
        self.released_before = 0;
        out
    }

    /// Payload bytes held.
    pub fn held_bytes(&self) -> usize {
        self.bytes
    }

    /// Samples that came after later ones were handed out, since the last
    /// [`take_late`](Self::take_late).
    pub fn take_late(&mut self) -> u64 {
        std::mem::take(&mut self.late)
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

    fn tf(frame: &str, child: &str, slope: f64) -> Vec<u8> {
        use toddler_msgs::ros::{Header, Quaternion, Time, Transform, TransformStamped};
        let half = -slope / 2.0;
        let t = TransformStamped {
            header: Header::new(Time::default(), frame),
            child_frame_id: child.to_string(),
            transform: Transform {
                rotation: Quaternion {
                    x: 0.0,
                    y: half.sin(),
                    z: 0.0,
                    w: half.cos(),
                },
                ..Default::default()
            },
        };
        toddler_msgs::cdr::to_cdr(&TFMessage { transforms: vec![t] })
    }

    /// The supervisor writes a bag's tf_static only once it shows the
    /// episode's ground: the slope must match, on world → ground.
    #[test]
    fn tf_static_shows_the_ground_only_at_its_own_slope() {
        assert!(shows_ground_at(&tf("world", "ground", 0.05), 0.05));
        assert!(shows_ground_at(&tf("world", "ground", 0.0), 0.0));
        assert!(!shows_ground_at(&tf("world", "ground", 0.0), 0.05), "the slope before");
        assert!(
            !shows_ground_at(&tf("world", "ground", 0.05), -0.05),
            "downhill is not uphill"
        );
        assert!(!shows_ground_at(&tf("world", "LHip", 0.05), 0.05), "another frame");
        assert!(!shows_ground_at(&tf("map", "ground", 0.05), 0.05), "another parent");
        assert!(!shows_ground_at(&[0, 1, 0, 0, 9], 0.0), "not a TFMessage");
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
        r.push_first(spec("episode"), "episode".into(), 20, vec![4]);
        push(&mut r, "episode", 20, 8);
        push(&mut r, "policy", 10, 5);
        push(&mut r, "policy", 10, 6);
        push(&mut r, "imu", 30, 7);
        let order = |v: Vec<Held>| v.iter().map(|h| h.bytes[0]).collect::<Vec<u8>>();
        assert_eq!(r.held_bytes(), 8);
        assert_eq!(order(r.release_before(30)), [3, 5, 6, 4, 2, 1, 8]);
        assert_eq!(r.held_bytes(), 1, "t = 30 is held");
        assert_eq!(order(r.release_before(30)), Vec::<u8>::new());
        assert_eq!(r.take_late(), 0);
        // Logged before what has gone out: out of order, counted.
        push(&mut r, "policy", 15, 9);
        assert_eq!(order(r.release_before(30)), [9]);
        assert_eq!(r.take_late(), 1);
        assert_eq!(r.take_late(), 0);
        assert_eq!(order(r.release_all()), [7]);
        assert_eq!(r.held_bytes(), 0);
        // A new bag: nothing it gets is late.
        push(&mut r, "imu", 5, 10);
        assert_eq!(r.take_late(), 0);
    }

    #[test]
    fn all_reached_is_the_oldest_newest_stamp_of_the_every_step_topics() {
        let mut d = Dedup::default();
        d.clear(100);
        let every: Vec<&str> = TOPICS.iter().filter(|t| t.every_step()).map(|t| t.name).collect();
        assert!(every.contains(&"reward") && !every.contains(&"sim_status"), "{every:?}");
        assert_eq!(d.any_reached(), None);
        for (i, name) in every.iter().enumerate() {
            assert_eq!(d.all_reached(), None, "before {name}");
            assert!(d.is_new(name, 100), "the episode's first step");
            assert!(i == 0 || d.is_new(name, 100 + i as u64));
        }
        assert_eq!(d.all_reached(), Some(100));
        assert_eq!(d.any_reached(), Some(99 + every.len() as u64));
        assert!(d.is_new("sim_status", 100), "sim_status does not hold the others back");
        assert_eq!(d.all_reached(), Some(100));
    }

    #[test]
    fn what_is_complete_waits_for_the_sim_status_that_is_due() {
        let mut d = Dedup::default();
        d.clear(1000);
        let every: Vec<&str> = TOPICS.iter().filter(|t| t.every_step()).map(|t| t.name).collect();
        assert_eq!(d.complete_before(20, Some(100)), None);
        for stamp in (1000..=1500).step_by(10) {
            for name in &every {
                assert!(d.is_new(name, stamp));
            }
        }
        // The every-step topics are at 1500; no status has come yet (the
        // first is due at the episode's first step).
        assert_eq!(d.complete_before(20, None), Some(1480));
        assert_eq!(d.complete_before(20, Some(100)), Some(1000));
        assert!(d.is_new("sim_status", 1000));
        assert_eq!(
            d.complete_before(20, Some(100)),
            Some(1100),
            "the next one is due at 1100"
        );
        assert!(d.is_new("sim_status", 1100));
        assert!(d.is_new("sim_status", 1200));
        assert!(d.is_new("sim_status", 1300));
        assert!(d.is_new("sim_status", 1400));
        assert_eq!(d.complete_before(20, Some(100)), Some(1480), "the lag bounds it again");
        // Every sample of a status that came late is still held when it comes.
        let mut r = Reorder::default();
        let spec = |n: &str| *TOPICS.iter().find(|t| t.name == n).unwrap();
        let mut d = Dedup::default();
        d.clear(0);
        for stamp in (0..=3000).step_by(10) {
            for name in &every {
                d.is_new(name, stamp);
                r.push(spec(name), name.to_string(), stamp, vec![1]);
            }
            if stamp == 1000 {
                r.release_before(d.complete_before(20, Some(1000)).unwrap());
            }
        }
        // The status of 1000 arrives after the others are at 3000.
        assert!(d.is_new("sim_status", 0));
        r.release_before(d.complete_before(20, Some(1000)).unwrap());
        assert!(d.is_new("sim_status", 1000));
        r.push(spec("sim_status"), "sim_status".into(), 1000, vec![2]);
        r.release_before(d.complete_before(20, Some(1000)).unwrap());
        assert_eq!(r.take_late(), 0, "held until its status came");
    }
}
