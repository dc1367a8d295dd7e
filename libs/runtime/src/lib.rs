//! What every flightstack process binary shares: the absolute-deadline loop
//! timer ([`DeadlineTimer`]), the loop woken by samples or its deadline
//! ([`wake_loop`]), the SIGINT/SIGTERM shutdown flag
//! ([`shutdown`]), the rate-limited heartbeat ([`HeartbeatSender`]), the
//! tracing setup ([`init_logging`]) and the opt-in real-time settings
//! (SCHED_FIFO, `mlockall`, CPU affinity: [`realtime`]). No law.

#![warn(missing_docs)]

mod deadline;
mod heartbeat;
pub mod realtime;
pub mod shutdown;
mod wake;

pub use deadline::{DeadlineTimer, Tick};
pub use heartbeat::{HeartbeatSender, HEARTBEAT_PERIOD_NS};
pub use wake::{wake_loop, Wake, WakeError};

/// The `--vehicle NAME` option every process takes: whose `<vehicle>/...`
/// streams it reads and writes.
#[derive(Debug, Clone, clap::Args)]
pub struct VehicleArg {
    /// Vehicle whose `<vehicle>/...` streams this process reads and writes.
    #[arg(long = "vehicle", default_value = "cf1")]
    pub name: String,
}

/// The log filter without `$RUST_LOG`: info, and iceoryx2's own messages from
/// errors up (otherwise every process warns that it found no iceoryx2 config file).
pub const DEFAULT_LOG_FILTER: &str = "info,iceoryx2_bb_loggers=error";

/// Logs `tracing` events to stderr at `$RUST_LOG` (default [`DEFAULT_LOG_FILTER`]),
/// without colours, so a parent process can prefix and forward the lines.
/// A log line that cannot be written is dropped: a process whose parent
/// (`launch`, which forwards its stderr) died must fly on, where
/// tracing-subscriber would report the failed write with `eprintln!`, which
/// panics on the broken pipe.
pub fn init_logging() {
    tracing_subscriber::fmt()
        .with_env_filter(
            tracing_subscriber::EnvFilter::try_from_default_env().unwrap_or_else(|_| DEFAULT_LOG_FILTER.into()),
        )
        .with_writer(|| LossyStderr)
        .with_ansi(false)
        .with_target(false)
        .init();
}

/// Standard error that reports every write as done, written or not.
struct LossyStderr;

impl std::io::Write for LossyStderr {
    fn write(&mut self, buf: &[u8]) -> std::io::Result<usize> {
        let _ = std::io::stderr().write_all(buf);
        Ok(buf.len())
    }

    fn flush(&mut self) -> std::io::Result<()> {
        let _ = std::io::stderr().flush();
        Ok(())
    }
}
