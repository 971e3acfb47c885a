//! Errors of the basic nodes' ports.

/// A port could not be opened or used.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[non_exhaustive]
pub enum PortError {
    /// The run's configuration is unusable.
    #[error("iceoryx2 configuration: {0}")]
    Config(String),
    /// A node, service or port could not be opened.
    #[error("cannot open {what}: {reason}")]
    Open {
        /// What.
        what: String,
        /// iceoryx2's reason.
        reason: String,
    },
    /// Sending, receiving or notifying failed.
    #[error("{what}: {reason}")]
    Io {
        /// What.
        what: String,
        /// iceoryx2's reason.
        reason: String,
    },
}

pub(crate) fn open_err(what: impl Into<String>, e: impl std::fmt::Debug) -> PortError {
    PortError::Open {
        what: what.into(),
        reason: format!("{e:?}"),
    }
}

pub(crate) fn io_err(what: impl Into<String>, e: impl std::fmt::Debug) -> PortError {
    PortError::Io {
        what: what.into(),
        reason: format!("{e:?}"),
    }
}
