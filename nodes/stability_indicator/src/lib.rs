//! The stability indicator of Li, Lowe & Ziemke (2013): the immediate reward
//! of Eq. 30 every control step, the fall rule that ends an episode, and the
//! end-of-episode summary. Plain logic, no DDS: `main.rs` wires it to topics.

pub mod config;
pub mod fall;
pub mod indicator;
pub mod node;
pub mod reward;

pub use config::IndicatorConfig;
pub use indicator::{Sample, StabilityIndicator};
