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
pub struct NodeClock {
    sim: Option<Subscription<Clock>>,
    /// The newest `/clock` value received, ns (sim mode).
    latest: AtomicU64,
}

impl NodeClock {
    /// System time.
    pub fn wall() -> Self {
        NodeClock {
            sim: None,
            latest: AtomicU64::new(0),
        }
    }

    /// Sim time from a `/clock` subscription.
    pub fn sim(clock: Subscription<Clock>) -> Self {
        NodeClock {
            sim: Some(clock),
            latest: AtomicU64::new(0),
        }
    }

    pub fn is_sim(&self) -> bool {
        self.sim.is_some()
    }

    /// The current time. In sim mode: the newest `/clock` value received
    /// (never goes backwards within one episode's clock stream).
    pub fn now(&self) -> Time {
        match &self.sim {
            None => wall_now(),
            Some(sub) => {
                while let Ok(Some((msg, _))) = sub.take() {
                    self.latest.store(msg.clock.as_nanos(), Ordering::Relaxed);
                }
                Time::from_nanos(self.latest.load(Ordering::Relaxed))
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
