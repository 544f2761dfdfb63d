//! Errors building a simulator from a URDF and a configuration.

#[derive(Debug, thiserror::Error)]
pub enum SimError {
    #[error("URDF does not parse: {0}")]
    Urdf(String),
    #[error("URDF has no link named {0}")]
    MissingLink(String),
    #[error("not supported by the simulator: {0}")]
    Unsupported(String),
    #[error("invalid configuration: {0}")]
    Config(String),
}
