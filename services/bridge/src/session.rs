//! The Zenoh side of the command line ([`ZenohArgs`]: mode, endpoints,
//! multicast scouting, Zenoh's own configuration file) and the session
//! configuration it makes. Secure by default: the bridge listens only on
//! the `--listen` endpoints and scouts by multicast only with
//! `--multicast-scouting`, whatever the file says; the file brings TLS,
//! authentication and access control.

use std::path::PathBuf;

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
    /// A Zenoh endpoint to listen on, e.g. tls/192.168.1.10:7447 (repeat
    /// for several; peer mode only). Without it the bridge listens on nothing.
    #[arg(long = "listen", value_name = "ENDPOINT")]
    pub listen: Vec<String>,
    /// Find other Zenoh nodes by UDP multicast (port 7446) and answer their
    /// scouting; off by default, so only --connect and --listen reach the bridge.
    #[arg(long)]
    pub multicast_scouting: bool,
    /// Zenoh's own configuration (JSON5): TLS, user-password authentication,
    /// access control (deploy/bridge/zenoh-secure.json5 is a commented
    /// example). Its mode, endpoints and scouting are the flags'.
    #[arg(long, value_name = "FILE")]
    pub zenoh_config: Option<PathBuf>,
}

impl ZenohArgs {
    /// The Zenoh configuration these options ask for; a combination that
    /// cannot work, or an endpoint Zenoh does not parse, is an error naming the flag.
    pub fn config(&self) -> anyhow::Result<zenoh::Config> {
        if self.mode == Mode::Client {
            anyhow::ensure!(self.listen.is_empty(), "--listen needs --mode peer: a client listens on nothing");
            anyhow::ensure!(
                !self.connect.is_empty() || self.multicast_scouting,
                "--mode client needs a --connect endpoint (or --multicast-scouting to find a router)"
            );
        }
        let mut config = match &self.zenoh_config {
            Some(file) => zenoh::Config::from_file(file)
                .map_err(|e| anyhow::anyhow!("{e}"))
                .with_context(|| format!("--zenoh-config {}", file.display()))?,
            None => zenoh::Config::default(),
        };
        let mut set = |key: &str, value: String, flag: &str| {
            config
                .insert_json5(key, &value)
                .map_err(|e| anyhow::anyhow!("{e}"))
                .with_context(|| format!("{flag} {value}"))
        };
        set("mode", json_string(self.mode.name()), "--mode")?;
        set("connect/endpoints", json_strings(&self.connect), "--connect")?;
        set("listen/endpoints", json_strings(&self.listen), "--listen")?;
        set("scouting/multicast/enabled", self.multicast_scouting.to_string(), "--multicast-scouting")?;
        // Each sample carries its sender's time (crate::export), so an importer can tell an old one.
        set("timestamping/enabled", "true".to_owned(), "timestamping")?;
        Ok(config)
    }

    /// Every endpoint given, connected to or listened on.
    pub fn endpoints(&self) -> impl Iterator<Item = &str> {
        self.connect.iter().chain(&self.listen).map(String::as_str)
    }
}

/// Whether `config` makes every peer prove who it is: user-password
/// authentication with a dictionary of users (what a listener checks) or a
/// user of its own (what a connecting bridge presents), or TLS with client
/// certificates (mutual TLS).
pub fn authenticates(config: &zenoh::Config) -> bool {
    let set = |key: &str| config.get_json(key).is_ok_and(|v| v != "null" && v != "\"\"" && v != "false");
    set("transport/auth/usrpwd/dictionary_file")
        || set("transport/auth/usrpwd/user")
        || set("transport/link/tls/enable_mtls")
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

    fn args(mode: Mode, connect: &[&str], listen: &[&str], multicast_scouting: bool) -> ZenohArgs {
        let owned = |v: &[&str]| v.iter().map(|s| s.to_string()).collect();
        ZenohArgs { mode, connect: owned(connect), listen: owned(listen), multicast_scouting, zenoh_config: None }
    }

    #[test]
    fn the_options_become_the_zenoh_configuration() {
        let config = args(Mode::Peer, &["tcp/127.0.0.1:7447"], &["tcp/127.0.0.1:7448"], false).config().unwrap();
        assert_eq!(config.get_json("mode").unwrap(), "\"peer\"");
        assert_eq!(config.get_json("connect/endpoints").unwrap(), "[\"tcp/127.0.0.1:7447\"]");
        assert_eq!(config.get_json("listen/endpoints").unwrap(), "[\"tcp/127.0.0.1:7448\"]");
        assert_eq!(config.get_json("scouting/multicast/enabled").unwrap(), "false");
        assert_eq!(config.get_json("timestamping/enabled").unwrap(), "true");
        let client = args(Mode::Client, &["tcp/127.0.0.1:7447"], &[], true).config().unwrap();
        assert_eq!(client.get_json("mode").unwrap(), "\"client\"");
        assert_eq!(client.get_json("scouting/multicast/enabled").unwrap(), "true");
    }

    #[test]
    fn by_default_it_listens_on_nothing_and_scouts_by_no_multicast_whatever_the_file_says() {
        let dir = std::env::temp_dir().join(format!("bridge-session-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let file = dir.join("open.json5");
        std::fs::write(
            &file,
            r#"{ listen: { endpoints: ["tcp/0.0.0.0:7447"] }, scouting: { multicast: { enabled: true } } }"#,
        )
        .unwrap();
        let from_file = ZenohArgs { zenoh_config: Some(file), ..args(Mode::Peer, &["tcp/127.0.0.1:7447"], &[], false) };
        let config = from_file.config().unwrap();
        assert_eq!(config.get_json("listen/endpoints").unwrap(), "[]");
        assert_eq!(config.get_json("scouting/multicast/enabled").unwrap(), "false");
        assert!(!authenticates(&config));
        let missing = ZenohArgs { zenoh_config: Some(dir.join("none.json5")), ..from_file.clone() };
        let error = format!("{:#}", missing.config().unwrap_err());
        assert!(error.starts_with("--zenoh-config ") && error.contains("none.json5"), "{error}");
        std::fs::remove_dir_all(&dir).unwrap();
    }

    #[test]
    fn the_shipped_secure_example_authenticates() {
        let example = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../../deploy/bridge/zenoh-secure.json5");
        let secure = ZenohArgs { zenoh_config: Some(example), ..args(Mode::Peer, &[], &["tcp/127.0.0.1:7447"], false) };
        assert!(authenticates(&secure.config().unwrap()));
    }

    #[test]
    fn combinations_that_cannot_work_name_the_flag() {
        let listen = args(Mode::Client, &["tcp/127.0.0.1:7447"], &["tcp/0.0.0.0:7447"], false).config().unwrap_err();
        assert!(listen.to_string().starts_with("--listen needs --mode peer"), "{listen}");
        let alone = args(Mode::Client, &[], &[], false).config().unwrap_err();
        assert!(alone.to_string().contains("needs a --connect endpoint"), "{alone}");
        let bad = args(Mode::Peer, &["127.0.0.1:7447"], &[], false).config().unwrap_err();
        assert!(format!("{bad:#}").starts_with("--connect [\"127.0.0.1:7447\"]"), "{bad:#}");
    }
}
