//! The `nao_sim` node's logic without DDS: the simulator's sensors as ROS 2
//! messages ([`convert`]), the lockstep stepping of docs/protocol.md
//! ([`stepper`]) and the node's parameters ([`params`]). `main.rs` only
//! moves messages.

pub mod convert;
pub mod params;
pub mod stepper;

pub use stepper::{StepMessages, StepWall, Stepper};
