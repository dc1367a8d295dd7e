//! The Zenoh side of the command line ([`ZenohArgs`]: mode, endpoints,
//! multicast scouting) and the session configuration it makes.

use anyhow::Context;

/// How the bridge joins Zenoh.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum Mode {
    /// Connects to the given endpoints and listens on its own (`--listen`,
    /// or a free port): two bridges need nothing else.
    Peer,
    /// Connects to one peer or router (`--connect`) and listens on nothing;
    /// the start fails while none answers.
    Client,
}

impl Mode {
    fn name(self) -> &'static str {
        match self {
            Mode::Peer => "peer",
            Mode::Client => "client",
        }
    }
}

/// The Zenoh options of the command line.
#[derive(Debug, Clone, PartialEq, Eq, clap::Args)]
pub struct ZenohArgs {
    /// Zenoh mode.
    #[arg(long, value_enum, default_value_t = Mode::Peer)]
    pub mode: Mode,
    /// A Zenoh endpoint to connect to, e.g. tcp/192.168.1.20:7447 (repeat for several).
    #[arg(long = "connect", value_name = "ENDPOINT")]
    pub connect: Vec<String>,
    /// A Zenoh endpoint to listen on, e.g. tcp/0.0.0.0:7447 (repeat for several; peer mode only).
    #[arg(long = "listen", value_name = "ENDPOINT")]
    pub listen: Vec<String>,
    /// Find no other Zenoh node by UDP multicast, only through --connect and
    /// --listen (tests on one machine, networks that drop multicast).
    #[arg(long)]
    pub no_multicast_scouting: bool,
}

impl ZenohArgs {
    /// The Zenoh configuration these options ask for; a combination that
    /// cannot work, or an endpoint Zenoh does not parse, is an error naming the flag.
    pub fn config(&self) -> anyhow::Result<zenoh::Config> {
        if self.mode == Mode::Client {
            anyhow::ensure!(self.listen.is_empty(), "--listen needs --mode peer: a client listens on nothing");
            anyhow::ensure!(
                !self.connect.is_empty() || !self.no_multicast_scouting,
                "--mode client with --no-multicast-scouting needs a --connect endpoint"
            );
        }
        let mut config = zenoh::Config::default();
        let mut set = |key: &str, value: String, flag: &str| {
            config
                .insert_json5(key, &value)
                .map_err(|e| anyhow::anyhow!("{e}"))
                .with_context(|| format!("{flag} {value}"))
        };
        set("mode", json_string(self.mode.name()), "--mode")?;
        if !self.connect.is_empty() {
            set("connect/endpoints", json_strings(&self.connect), "--connect")?;
        }
        if !self.listen.is_empty() {
            set("listen/endpoints", json_strings(&self.listen), "--listen")?;
        }
        if self.no_multicast_scouting {
            set("scouting/multicast/enabled", "false".to_owned(), "--no-multicast-scouting")?;
        }
        Ok(config)
    }
}

/// `text` as a JSON string (an endpoint holds no quote or backslash Zenoh accepts, but escape anyway).
fn json_string(text: &str) -> String {
    serde_json::Value::from(text).to_string()
}

/// `texts` as a JSON array of strings.
fn json_strings(texts: &[String]) -> String {
    serde_json::Value::from(texts.to_vec()).to_string()
}

#[cfg(test)]
mod tests {
    use super::*;

    fn args(mode: Mode, connect: &[&str], listen: &[&str], no_multicast_scouting: bool) -> ZenohArgs {
        let owned = |v: &[&str]| v.iter().map(|s| s.to_string()).collect();
        ZenohArgs { mode, connect: owned(connect), listen: owned(listen), no_multicast_scouting }
    }

    #[test]
    fn the_options_become_the_zenoh_configuration() {
        let config = args(Mode::Peer, &["tcp/127.0.0.1:7447"], &["tcp/127.0.0.1:7448"], true).config().unwrap();
        assert_eq!(config.get_json("mode").unwrap(), "\"peer\"");
        assert_eq!(config.get_json("connect/endpoints").unwrap(), "[\"tcp/127.0.0.1:7447\"]");
        assert_eq!(config.get_json("listen/endpoints").unwrap(), "[\"tcp/127.0.0.1:7448\"]");
        assert_eq!(config.get_json("scouting/multicast/enabled").unwrap(), "false");
        let client = args(Mode::Client, &["tcp/127.0.0.1:7447"], &[], false).config().unwrap();
        assert_eq!(client.get_json("mode").unwrap(), "\"client\"");
    }

    #[test]
    fn combinations_that_cannot_work_name_the_flag() {
        let listen = args(Mode::Client, &["tcp/127.0.0.1:7447"], &["tcp/0.0.0.0:7447"], false).config().unwrap_err();
        assert!(listen.to_string().starts_with("--listen needs --mode peer"), "{listen}");
        let alone = args(Mode::Client, &[], &[], true).config().unwrap_err();
        assert!(alone.to_string().contains("needs a --connect endpoint"), "{alone}");
        let bad = args(Mode::Peer, &["127.0.0.1:7447"], &[], true).config().unwrap_err();
        assert!(format!("{bad:#}").starts_with("--connect [\"127.0.0.1:7447\"]"), "{bad:#}");
    }
}
