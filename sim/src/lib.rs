//! toddler_sim: a Rapier model of the NAO H25 V5, built from `sim/urdf/nao.urdf`, as a plain
//! library (no DDS). The `nao_sim` node wraps [`NaoSim`]: reset to StandInit on a ground of a
//! given slope and friction, joint position commands through a filter that keeps bad commands out
//! of the physics, lockstep stepping in control periods, NAO's sensors plus ground truth, and the
//! `tf` transforms of every URDF joint.
//!
//! See `sim/README.md` for the model, the default timing and the measured numbers.

mod command;
mod config;
mod error;
mod frame;
mod layout;
mod model;
mod pose;
mod sensors;
mod servo;
mod sim;
mod transforms;
mod world;

pub use command::{CommandCounters, Rejection};
pub use config::SimConfig;
pub use error::SimError;
pub use pose::STAND_INIT;
pub use sensors::{Foot, GroundTruth, Imu, JointSensors, Sensors};
pub use sim::NaoSim;
pub use transforms::{GROUND_FRAME, LinkTransform, WORLD_FRAME};
