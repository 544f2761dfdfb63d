//! The `nao_sim` node's logic without DDS: the simulator's sensors as ROS 2
//! messages ([`convert`]) and the lockstep stepping of docs/protocol.md
//! ([`stepper`]). `main.rs` only moves messages.

pub mod convert;
pub mod stepper;

pub use stepper::{StepMessages, StepWall, Stepper};
