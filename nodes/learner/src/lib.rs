//! toddler_learner: the learning module of Li, Lowe & Ziemke (2013) — layered CPG,
//! Gaussian actor and episodic Natural Actor-Critic — as a plain library with no DDS.
//! See `SPEC.md` sections 2–4 and 10 for the model and the choices made here.

pub mod actor;
pub mod config;
pub mod cpg;
pub mod hopf;
pub mod motorneuron;
pub mod roll;
pub mod sensor_neuron;
