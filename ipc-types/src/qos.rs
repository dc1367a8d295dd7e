//! The bus's quality-of-service choices, per stream, in one place.

use core::time::Duration;

use crate::Stream;

/// How long an events publisher waits for a full subscriber queue to drain
/// before `publish` gives up on that subscriber and returns an error.
pub(crate) const EVENT_DELIVERY_TIMEOUT: Duration = Duration::from_millis(20);

/// Service and port settings of one stream.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) struct Qos {
    /// Samples a late subscriber receives on connecting.
    pub history: usize,
    /// Samples queued per publisher in each subscriber.
    pub buffer: usize,
    /// True: a full queue overwrites its oldest sample (publisher never blocks).
    /// False: the publisher waits up to [`EVENT_DELIVERY_TIMEOUT`], then fails.
    pub overwrite_oldest: bool,
    /// Publishers (and notifiers) the service admits.
    pub max_publishers: usize,
    /// Subscribers (and listeners) the service admits.
    pub max_subscribers: usize,
}

/// State streams: only the newest value matters; a short queue lets a
/// reader that polls every 2 ms (the recorder, `launch`, `tail`) see every
/// sample of the fastest stream (setpoints, about 320 a second and in
/// pairs a few microseconds apart) even when it runs 20 ms late.
const STATE: Qos = Qos { history: 1, buffer: 8, overwrite_oldest: true, max_publishers: 2, max_subscribers: 16 };

impl Stream {
    /// The settings this stream's services and ports are opened with.
    pub(crate) fn qos(self) -> Qos {
        match self {
            // Commands: a queue that loses nothing; no history, so a process
            // that starts late never acts on an old Arm.
            Stream::Events => Qos { history: 0, buffer: 64, overwrite_oldest: false, max_publishers: 8, ..STATE },
            // Every process publishes its own heartbeat.
            Stream::Heartbeat => Qos { max_publishers: 16, ..STATE },
            Stream::Pose
            | Stream::PositionCommand
            | Stream::Setpoint
            | Stream::VehicleTelemetry
            | Stream::ControllerTelemetry
            | Stream::Failsafe
            | Stream::Truth => STATE,
        }
    }
}
