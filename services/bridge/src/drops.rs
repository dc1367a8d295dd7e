//! Samples the bridge could not pass on (bytes of the wrong size, a NaN, a
//! refused publish), warned about at most once a second per route with how
//! many since the last warning: a flood of bad samples must not become a
//! flood of log lines.

use crate::Route;

/// Least time between two warnings about one route, ns.
pub const WARN_PERIOD_NS: u64 = 1_000_000_000;

/// Counts the dropped samples of each route and logs them, rate-limited.
#[derive(Debug)]
pub struct Drops {
    routes: Vec<RouteDrops>,
}

#[derive(Debug, Clone, Copy, Default)]
struct RouteDrops {
    /// Dropped since the last warning.
    unreported: u64,
    /// When the last warning went out, ns.
    warned_ns: Option<u64>,
}

impl Drops {
    /// No drops yet on any of `routes` routes.
    pub fn new(routes: usize) -> Self {
        Self { routes: vec![RouteDrops::default(); routes] }
    }

    /// Counts `count` samples of `routes[index]` dropped at `now_ns` (ns)
    /// because of `reason`, and logs a warning if the last is at least
    /// [`WARN_PERIOD_NS`] old.
    pub fn dropped(&mut self, index: usize, route: &Route, count: u64, now_ns: u64, reason: &dyn std::fmt::Display) {
        if let Some(total) = self.due(index, count, now_ns) {
            tracing::warn!(stream = %route, dropped = total, "samples dropped, not passed on; the latest: {reason}");
        }
    }

    /// The drops to report now, if a warning is due: the pure rate limit behind [`Drops::dropped`].
    fn due(&mut self, index: usize, count: u64, now_ns: u64) -> Option<u64> {
        let route = &mut self.routes[index];
        route.unreported += count;
        let due = route.unreported > 0 && route.warned_ns.is_none_or(|t| now_ns.saturating_sub(t) >= WARN_PERIOD_NS);
        due.then(|| {
            route.warned_ns = Some(now_ns);
            std::mem::take(&mut route.unreported)
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn one_warning_a_second_per_route_counting_the_drops_between() {
        let ms = 1_000_000;
        let mut drops = Drops::new(2);
        // A bad sample every 10 ms on route 0 for 2.5 s.
        let warned: Vec<(u64, u64)> =
            (0..250).filter_map(|i| drops.due(0, 1, i * 10 * ms).map(|n| (i * 10, n))).collect();
        assert_eq!(warned, [(0, 1), (1000, 100), (2000, 100)]);
        // Route 1 has its own limit; nothing dropped, nothing said.
        assert_eq!(drops.due(1, 1, 2_010 * ms), Some(1));
        assert_eq!(drops.due(1, 0, 9_000 * ms), None);
        // The 49 since t = 2 s come with the next one.
        assert_eq!(drops.due(0, 1, 5_000 * ms), Some(50));
    }
}
