//! Errors of the simulator's public API: bad configuration or bad commands are reported, never panicked on.

use thiserror::Error;

/// What can go wrong when building a scene or commanding a controller.
#[derive(Debug, Clone, PartialEq, Error)]
pub enum SimError {
    /// A [`crate::SceneConfig`] field is out of range or not finite.
    #[error("invalid scene configuration: {0}")]
    InvalidConfig(String),
    /// A command carries a non-finite number or an impossible value.
    #[error("invalid command: {0}")]
    InvalidCommand(String),
}
