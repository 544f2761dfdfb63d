//! The supervisor of Li, Lowe & Ziemke (2013): it runs episodes (reset the
//! simulator on a slope, announce the episode, watch it until the time limit
//! or a fall, collect the summary and the learner's update), follows the
//! experiment schedules of SPEC section 6, records every episode to its own
//! MCAP file and writes the run summary. Plain logic here; `main.rs` wires it
//! to DDS.

pub mod config;
pub mod recording;
pub mod schedule;
pub mod settings;
pub mod summary;

pub use config::SupervisorConfig;
pub use schedule::Schedule;
