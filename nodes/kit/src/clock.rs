//! Node time: wall clock, or sim time from `/clock` when `use_sim_time` is on.
//!
//! ros2-client has its own sim-time machinery, but it lives in the `Spinner`
//! and subscribes to `/clock` as `builtin_interfaces/msg/Time`, while ROS 2
//! publishes `rosgraph_msgs/msg/Clock` there. Running it would advertise a
//! second, wrong type on `/clock` and never match the real publisher. So no
//! toddler node runs the spinner; this module subscribes to `/clock` with the
//! standard type instead, and [`NodeClock::now`] drains it on demand (no
//! thread, nothing to race with the lockstep loop).
//!
//! Until the first `/clock` sample arrives, sim time is zero, as in rclcpp.
//! Lockstep nodes should take the time of a step from the stamps they
//! receive; `now()` is for logs and for stamping messages that are not
//! answers.

use std::sync::atomic::{AtomicU64, Ordering};

use ros2_client::Subscription;
use toddler_msgs::ros::{Clock, Time};

/// A node's clock.
pub enum NodeClock {
    /// System time.
    Wall,
    /// Sim time: the `/clock` subscription and the newest value it gave, ns.
    /// The value is atomic because `now()` takes `&self` from any thread;
    /// the subscription is boxed so that `Wall` stays small.
    Sim {
        clock: Box<Subscription<Clock>>,
        latest: AtomicU64,
    },
}

impl NodeClock {
    /// Sim time from a `/clock` subscription.
    pub fn sim(clock: Subscription<Clock>) -> Self {
        NodeClock::Sim {
            clock: Box::new(clock),
            latest: AtomicU64::new(0),
        }
    }

    pub fn is_sim(&self) -> bool {
        matches!(self, NodeClock::Sim { .. })
    }

    /// The current time. In sim mode: the newest `/clock` value received
    /// (never goes backwards within one episode's clock stream).
    pub fn now(&self) -> Time {
        match self {
            NodeClock::Wall => wall_now(),
            NodeClock::Sim { clock, latest } => {
                while let Ok(Some((msg, _))) = clock.take() {
                    latest.store(msg.clock.as_nanos(), Ordering::Relaxed);
                }
                Time::from_nanos(latest.load(Ordering::Relaxed))
            }
        }
    }
}

/// The system time (what `/rosout` records are stamped with, as rcutils does
/// whatever the node's clock).
pub fn wall_now() -> Time {
    let d = std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .unwrap_or_default();
    Time::from_nanos(d.as_nanos() as u64)
}
