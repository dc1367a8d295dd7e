//! The crate's two error types: [`BusError`] for the iceoryx2 helpers and
//! stream names, [`PayloadError`] for reading or building payload fields.

/// A boxed iceoryx2 error kept as the `source` of a [`BusError`].
pub type IpcSource = Box<dyn std::error::Error + Send + Sync + 'static>;

/// Everything that can fail while naming a stream, building a node or moving
/// a sample through iceoryx2. Each variant names what it was working on.
#[derive(Debug, thiserror::Error)]
pub enum BusError {
    /// A vehicle name was empty, too long or used a character outside `[a-z0-9_-]`.
    #[error("invalid vehicle name {name:?}: {reason}")]
    InvalidVehicleName {
        /// The rejected name.
        name: String,
        /// Why it was rejected.
        reason: &'static str,
    },
    /// The iceoryx2 file prefix (argument or `FLIGHTSTACK_IOX_PREFIX`) is not a valid file name.
    #[error("invalid iceoryx2 prefix {prefix:?}: not a valid file name")]
    InvalidPrefix {
        /// The rejected prefix.
        prefix: String,
    },
    /// The iceoryx2 node could not be created (bad name or no shared-memory access).
    #[error("cannot create iceoryx2 node {name:?}")]
    Node {
        /// The node name that was asked for.
        name: String,
        /// The underlying iceoryx2 error.
        #[source]
        source: IpcSource,
    },
    /// An iceoryx2 operation on one service failed.
    #[error("service {service:?}: cannot {action}")]
    Ipc {
        /// The service name, `<vehicle>/<stream>`.
        service: String,
        /// What was being done, e.g. "create publisher" or "send sample".
        action: &'static str,
        /// The underlying iceoryx2 error.
        #[source]
        source: IpcSource,
    },
    /// A sample with a NaN or infinite float was refused before it reached the bus.
    #[error("service {service:?}: refusing to publish a sample with a non-finite field: {sample}")]
    NonFinite {
        /// The service name, `<vehicle>/<stream>`.
        service: String,
        /// The refused sample, `Debug`-formatted.
        sample: String,
    },
}

/// A payload field that does not hold a valid value.
#[derive(Debug, Clone, Copy, PartialEq, Eq, thiserror::Error)]
pub enum PayloadError {
    /// A `u8` on the bus is no variant of the enum it encodes.
    #[error("{value} is no valid {kind}")]
    UnknownVariant {
        /// The enum's name, e.g. `FlightPhase`.
        kind: &'static str,
        /// The value found.
        value: u8,
    },
    /// More adaptive weights were given than `ControllerTelemetry` can carry.
    #[error("{given} adaptive weights do not fit into {capacity}")]
    TooManyWeights {
        /// How many were given.
        given: usize,
        /// How many fit.
        capacity: usize,
    },
}
