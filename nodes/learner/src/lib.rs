//! toddler_learner: the learning module of Li, Lowe & Ziemke (2013) — layered CPG,
//! Gaussian actor and episodic Natural Actor-Critic — as a plain library with no DDS.
//! See `docs/SPEC.md` sections 2–4 and 10 for the model and the choices made here; every
//! choice is a parameter in [`config`].
//!
//! One file per concept: [`hopf`] (Eq. 1–3), [`motorneuron`] (Eq. 5–8),
//! [`sensor_neuron`] (Eq. 10, App. A), [`roll`], [`cpg`] (Eq. 9), [`actor`]
//! (Eq. 13–16, A1–A4), [`enac`] (Schema 1, Eq. 21–29), [`update_rule`] (AR > GAR),
//! [`checkpoint`], [`config`], [`limits`] (the URDF's joint limits the commands are
//! kept within), and the façade [`learner::Learner`]. The node's logic without DDS:
//! [`node`] (episodes, lockstep answers, checkpoints, decisions), [`params`] (its ROS
//! parameters) and [`sensors`] (messages → sensor-neuron input); `main.rs` only
//! moves messages.

pub mod actor;
pub mod checkpoint;
pub mod config;
pub mod cpg;
pub mod enac;
pub mod hopf;
pub mod learner;
pub mod limits;
pub mod motorneuron;
pub mod node;
pub mod params;
pub mod roll;
pub mod sensor_neuron;
pub mod sensors;
pub mod update_rule;

pub use checkpoint::CheckpointError;
pub use config::{ConfigError, LearnerConfig};
pub use learner::{Command, CpgSnapshot, JOINT_NAMES, Learner, PolicyDecision, Reason};
pub use sensor_neuron::SensorInput;
