//! Open or closed, and why: the connection state every link of ours
//! (the simulated Crazyflie, the UDP link) reports through
//! `crazyflie_link::ConnectionTrait`.

use crazyflie_link::ConnectionStatus;
use tokio::sync::watch;

/// A connection's state: open until closed once, with a reason.
#[derive(Debug)]
pub struct LinkStatus(watch::Sender<Option<String>>);

impl LinkStatus {
    /// An open connection.
    pub fn open() -> Self {
        Self(watch::channel(None).0)
    }

    /// A connection that was never open, with `reason`.
    pub fn closed(reason: &str) -> Self {
        Self(watch::channel(Some(reason.to_owned())).0)
    }

    /// Close with `reason`, unless already closed (the first reason stays).
    pub fn close(&self, reason: &str) {
        self.0.send_if_modified(|s| {
            let open = s.is_none();
            if open {
                *s = Some(reason.into());
            }
            open
        });
    }

    /// Why it closed, `None` while open.
    pub fn closed_reason(&self) -> Option<String> {
        self.0.borrow().clone()
    }

    /// As crazyflie-link reports it.
    pub fn status(&self) -> ConnectionStatus {
        match self.closed_reason() {
            Some(reason) => ConnectionStatus::Disconnected(reason),
            None => ConnectionStatus::Connected,
        }
    }

    /// Waits until closed and returns why.
    pub async fn wait_closed(&self) -> String {
        let mut status = self.0.subscribe();
        let reason = match status.wait_for(|s| s.is_some()).await {
            Ok(reason) => reason.clone().unwrap_or_default(),
            // Unreachable while `self` holds the sender; kept total.
            Err(_) => "link gone".into(),
        };
        reason
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[tokio::test]
    async fn the_first_reason_to_close_stays() {
        let status = LinkStatus::open();
        assert!(matches!(status.status(), ConnectionStatus::Connected));
        status.close("timeout");
        status.close("closed by the client");
        assert_eq!(status.wait_closed().await, "timeout");
        assert!(matches!(status.status(), ConnectionStatus::Disconnected(r) if r == "timeout"));
    }
}
