//! Which streams cross: a [`Route`] is one `<vehicle>/<stream>` given to
//! `--export` or `--import`; [`Routes`] are all of them, checked so that no
//! stream goes both ways through one bridge (it would echo back and forth).

use std::fmt;

use ipc_types::Stream;

/// One stream of one vehicle, `<vehicle>/<stream>`.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Route {
    /// The vehicle's name, e.g. `cf1`.
    pub vehicle: String,
    /// The stream, e.g. [`Stream::Pose`].
    pub stream: Stream,
}

impl Route {
    /// Parses `<vehicle>/<stream>`, e.g. `cf1/pose`; the error names the
    /// known streams (clap adds the flag's name).
    pub fn parse(text: &str) -> Result<Self, String> {
        match recorder::parse_stream_name(text) {
            Some((vehicle, stream)) => Ok(Self { vehicle: vehicle.to_owned(), stream }),
            None => {
                let known: Vec<&str> = Stream::all().iter().map(Stream::suffix).collect();
                Err(format!(
                    "not <vehicle>/<stream>: the vehicle is 1 to 64 of a-z, 0-9, '_' and '-', the stream one of {}",
                    known.join(", ")
                ))
            }
        }
    }
}

impl fmt::Display for Route {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{}/{}", self.vehicle, self.stream.suffix())
    }
}

/// The streams a bridge exports (local bus to Zenoh) and imports (Zenoh to
/// local bus): none twice, none both ways.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Routes {
    /// Local streams published on Zenoh.
    pub exports: Vec<Route>,
    /// Zenoh streams published on the local bus.
    pub imports: Vec<Route>,
}

impl Routes {
    /// Checks `exports` and `imports`: a stream given twice, or both
    /// exported and imported, is an error naming it; so is no stream at all.
    pub fn new(exports: Vec<Route>, imports: Vec<Route>) -> Result<Self, String> {
        if exports.is_empty() && imports.is_empty() {
            return Err("nothing to bridge: give at least one --export or --import".to_owned());
        }
        for (flag, routes) in [("--export", &exports), ("--import", &imports)] {
            if let Some((_, twice)) = routes.iter().enumerate().find(|(i, r)| routes[..*i].contains(r)) {
                return Err(format!("{flag} {twice} is given twice"));
            }
        }
        if let Some(both) = exports.iter().find(|r| imports.contains(r)) {
            return Err(format!(
                "{both} is both exported and imported: its samples would come back to the bus they left"
            ));
        }
        Ok(Self { exports, imports })
    }

    /// The vehicles of every route, each once, in the order first given
    /// (exports first): the bridge sends a heartbeat for each.
    pub fn vehicles(&self) -> Vec<&str> {
        let mut vehicles: Vec<&str> = Vec::new();
        for route in self.exports.iter().chain(&self.imports) {
            if !vehicles.contains(&route.vehicle.as_str()) {
                vehicles.push(&route.vehicle);
            }
        }
        vehicles
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn routes(names: &[&str]) -> Vec<Route> {
        names.iter().map(|n| Route::parse(n).unwrap()).collect()
    }

    #[test]
    fn stream_names_parse_and_bad_ones_list_the_streams() {
        let route = Route::parse("cf1/position-command").unwrap();
        assert_eq!((route.vehicle.as_str(), route.stream), ("cf1", Stream::PositionCommand));
        assert_eq!(route.to_string(), "cf1/position-command");
        for bad in ["cf1/posse", "pose", "CF1/pose", "/pose"] {
            let error = Route::parse(bad).unwrap_err();
            assert!(error.contains("pose, position-command, setpoint") && error.contains("truth"), "{bad}: {error}");
        }
    }

    #[test]
    fn a_stream_twice_or_both_ways_is_refused() {
        let ok = Routes::new(routes(&["cf1/pose", "cf2/pose"]), routes(&["cf1/position-command"])).unwrap();
        assert_eq!(ok.vehicles(), ["cf1", "cf2"]);
        let twice = Routes::new(routes(&["cf1/pose", "cf1/events", "cf1/pose"]), vec![]).unwrap_err();
        assert_eq!(twice, "--export cf1/pose is given twice");
        let both = Routes::new(routes(&["cf1/pose"]), routes(&["cf1/pose"])).unwrap_err();
        assert!(both.starts_with("cf1/pose is both exported and imported"), "{both}");
        assert!(Routes::new(vec![], vec![]).is_err());
    }
}
