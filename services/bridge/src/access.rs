//! Which imports a bridge may make. Importing a stream that commands a
//! vehicle (`position-command`, `events`) needs `--allow-command-import` and
//! a session whose peers must authenticate (Zenoh's user-password or mutual
//! TLS, from `--zenoh-config`); `--insecure-loopback-commands` stands in for
//! the authentication in tests, and only with every endpoint on loopback and
//! no scouting. A stream the link process publishes (`setpoint`, `pose`,
//! `heartbeat`, `truth`, `vehicle-telemetry`) is refused onto a bus where a
//! link process flies when the bridge starts: two sources would take turns.

use ipc_types::Stream;

use crate::Route;

/// The import permissions the command line and the session give.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Permissions {
    /// `--allow-command-import`.
    pub command_import: bool,
    /// The Zenoh configuration makes every peer authenticate.
    pub authenticated: bool,
    /// `--insecure-loopback-commands` with every endpoint on loopback and no scouting.
    pub loopback_only: bool,
    /// A link process (`radio`, `sim-plant`) is on the local bus.
    pub link_flies: bool,
}

/// Whether `route` commands a vehicle.
pub fn commands(route: &Route) -> bool {
    matches!(route.stream, Stream::PositionCommand | Stream::Events)
}

/// Whether the link process publishes `route` on a flying bus.
fn link_publishes(route: &Route) -> bool {
    matches!(
        route.stream,
        Stream::Setpoint | Stream::Pose | Stream::Heartbeat | Stream::Truth | Stream::VehicleTelemetry
    )
}

/// Checks every import against `permissions`; the first refused one is an
/// error saying what to configure.
pub fn check_imports(imports: &[Route], permissions: Permissions) -> Result<(), String> {
    for route in imports {
        if commands(route) && !permissions.command_import {
            return Err(format!(
                "--import {route} commands the vehicle: add --allow-command-import, with a --zenoh-config that \
                 authenticates every peer (deploy/bridge/zenoh-secure.json5)"
            ));
        }
        if commands(route) && !permissions.authenticated && !permissions.loopback_only {
            return Err(format!(
                "--import {route}: any peer that reaches this bridge could command the vehicle; give a \
                 --zenoh-config with user-password authentication or mutual TLS \
                 (deploy/bridge/zenoh-secure.json5; --insecure-loopback-commands only for tests on one machine)"
            ));
        }
        if link_publishes(route) && permissions.link_flies {
            return Err(format!(
                "--import {route}: a link process flies on this bus and publishes {route} itself; the imported \
                 samples would take turns with its own"
            ));
        }
    }
    Ok(())
}

/// Whether `endpoint` (e.g. `tcp/127.0.0.1:7447`) is on loopback.
pub fn on_loopback(endpoint: &str) -> bool {
    let address = endpoint.split_once('/').map_or(endpoint, |(_, a)| a);
    let host = address.rsplit_once(':').map_or(address, |(h, _)| h);
    let host = host.trim_start_matches('[').trim_end_matches(']');
    host == "localhost" || host.parse::<std::net::IpAddr>().is_ok_and(|ip| ip.is_loopback())
}

#[cfg(test)]
mod tests {
    use super::*;

    const NONE: Permissions =
        Permissions { command_import: false, authenticated: false, loopback_only: false, link_flies: false };

    fn route(text: &str) -> Route {
        Route::parse(text).unwrap()
    }

    #[test]
    fn a_command_import_needs_the_flag_and_authentication_or_loopback() {
        let commands = [route("cf1/position-command")];
        let error = check_imports(&commands, NONE).unwrap_err();
        assert!(error.contains("add --allow-command-import"), "{error}");
        let flagged = Permissions { command_import: true, ..NONE };
        let error = check_imports(&[route("cf1/events")], flagged).unwrap_err();
        assert!(error.contains("user-password authentication or mutual TLS"), "{error}");
        assert!(check_imports(&commands, Permissions { authenticated: true, ..flagged }).is_ok());
        assert!(check_imports(&commands, Permissions { loopback_only: true, ..flagged }).is_ok());
        assert!(check_imports(&[route("cf1/pose")], NONE).is_ok(), "state streams need neither");
    }

    #[test]
    fn the_links_streams_are_never_imported_where_a_link_flies() {
        let flying = Permissions { link_flies: true, ..NONE };
        for stream in ["setpoint", "pose", "heartbeat", "truth", "vehicle-telemetry"] {
            let error = check_imports(&[route(&format!("cf1/{stream}"))], flying).unwrap_err();
            assert!(error.contains("a link process flies on this bus"), "{stream}: {error}");
        }
        assert!(check_imports(&[route("cf1/controller-telemetry")], flying).is_ok());
        assert!(check_imports(&[route("cf1/setpoint")], NONE).is_ok(), "no link: a ground station's bus");
    }

    #[test]
    fn loopback_endpoints_are_told_apart() {
        for local in ["tcp/127.0.0.1:7447", "tcp/[::1]:7447", "udp/localhost:7447", "tcp/127.0.0.2:1"] {
            assert!(on_loopback(local), "{local}");
        }
        for remote in ["tcp/0.0.0.0:7447", "tcp/[::]:7447", "tcp/192.168.1.20:7447", "tls/lab-pc:7447"] {
            assert!(!on_loopback(remote), "{remote}");
        }
    }
}
