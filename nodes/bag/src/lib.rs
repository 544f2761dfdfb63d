//! Episode recordings: one MCAP file per episode, ROS 2 profile, as
//! `notes/mcap.md` found Foxglove, Lichtblick, rosbag2 and the MCAP readers
//! need them:
//! - profile `ros2`, messages `cdr` exactly as received, schemas `ros2msg`
//!   generated from the `.msg` files ([`toddler_msgs::definition`]);
//! - `offered_qos_profiles` on every channel, in rosbag2's integer form
//!   (readable by Humble and later), and `topic_type_hash` (REP-2011, as
//!   Jazzy's rosbag2 writes it);
//! - log time = publish time = header stamp = simulated time;
//! - zstd chunks, compressed on the writing thread;
//! - metadata records only before the first schema and after the last
//!   message, never in between: an mcap-rust metadata record closes the open
//!   chunk, and a chunk without messages makes Lichtblick/Foxglove start the
//!   timeline in 1970.

mod qos;
mod writer;

pub use qos::OfferedQos;
pub use writer::{BagError, EpisodeBag, LIBRARY};
