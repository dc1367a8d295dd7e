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
    /// Connects to the given endpoints and listens on the `--listen` ones
    /// (none given: on nothing).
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
        // No connections to peers that a connected one tells of: only the endpoints given.
        set("scouting/gossip/enabled", "false".to_owned(), "gossip")?;
        // The exporter stamps each sample with its own time (crate::export);
        // a session with timestamping on would stamp unstamped arrivals with
        // "now" and restamp ones from a clock ahead, hiding their age.
        set("timestamping/enabled", "false".to_owned(), "timestamping")?;
        Ok(config)
    }

    /// Every endpoint given, connected to or listened on.
    pub fn endpoints(&self) -> impl Iterator<Item = &str> {
        self.connect.iter().chain(&self.listen).map(String::as_str)
    }
}

/// Whether `config` makes every peer of a bridge with these `args` prove
/// who it is. User-password authentication checks only the peers that
/// connect to a listener, and only with a dictionary holding at least one
/// `user:password` entry (Zenoh turns it off otherwise): so it counts for a
/// bridge that connects to nothing. Mutual TLS counts when every endpoint is
/// `tls/` (a `tcp/` one beside it is open).
pub fn authenticates(config: &zenoh::Config, args: &ZenohArgs) -> bool {
    let text = |key: &str| config.get_json(key).ok().and_then(|v| serde_json::from_str::<String>(&v).ok());
    let dictionary = text("transport/auth/usrpwd/dictionary_file").and_then(|file| std::fs::read_to_string(file).ok());
    let has_users = dictionary
        .is_some_and(|d| d.lines().any(|l| l.split_once(':').is_some_and(|(u, p)| !u.is_empty() && !p.is_empty())));
    let mtls = config.get_json("transport/link/tls/enable_mtls").is_ok_and(|v| v == "true");
    let all_tls = args.endpoints().next().is_some() && args.endpoints().all(|e| e.starts_with("tls/"));
    (has_users && args.connect.is_empty() && !args.multicast_scouting) || (mtls && all_tls)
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
        assert_eq!(config.get_json("timestamping/enabled").unwrap(), "false");
        assert_eq!(config.get_json("scouting/gossip/enabled").unwrap(), "false");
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
        assert!(!authenticates(&config, &from_file));
        let missing = ZenohArgs { zenoh_config: Some(dir.join("none.json5")), ..from_file.clone() };
        let error = format!("{:#}", missing.config().unwrap_err());
        assert!(error.starts_with("--zenoh-config ") && error.contains("none.json5"), "{error}");
        std::fs::remove_dir_all(&dir).unwrap();
    }

    #[test]
    fn only_a_listener_with_users_in_its_dictionary_or_mutual_tls_everywhere_authenticates() {
        let dir = std::env::temp_dir().join(format!("bridge-auth-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let with_dictionary = |name: &str, users: &str| {
            let dictionary = dir.join(format!("{name}.txt"));
            std::fs::write(&dictionary, users).unwrap();
            let file = dir.join(format!("{name}.json5"));
            let usrpwd = format!(
                r#"user: "lab-pc", password: "secret", dictionary_file: {:?}"#,
                dictionary.display().to_string()
            );
            std::fs::write(&file, format!("{{ transport: {{ auth: {{ usrpwd: {{ {usrpwd} }} }} }} }}")).unwrap();
            file
        };
        let listening =
            |file| ZenohArgs { zenoh_config: Some(file), ..args(Mode::Peer, &[], &["tcp/127.0.0.1:7447"], false) };
        let users = listening(with_dictionary("users", "ground:ground-secret\n"));
        assert!(authenticates(&users.config().unwrap(), &users));
        // An empty dictionary turns Zenoh's check off; a user alone checks nobody.
        let empty = listening(with_dictionary("empty", "\n"));
        assert!(!authenticates(&empty.config().unwrap(), &empty));
        // Connecting out, usrpwd does not check the side that accepts.
        let connecting = ZenohArgs { connect: vec!["tcp/127.0.0.1:7448".into()], ..users.clone() };
        assert!(!authenticates(&connecting.config().unwrap(), &connecting));
        let mtls = dir.join("mtls.json5");
        std::fs::write(&mtls, "{ transport: { link: { tls: { enable_mtls: true } } } }").unwrap();
        let tls_only = ZenohArgs {
            zenoh_config: Some(mtls.clone()),
            ..args(Mode::Peer, &["tls/lab-pc:7447"], &["tls/0.0.0.0:7447"], false)
        };
        assert!(authenticates(&tls_only.config().unwrap(), &tls_only));
        let tcp_beside =
            ZenohArgs { listen: vec!["tls/0.0.0.0:7447".into(), "tcp/0.0.0.0:7448".into()], ..tls_only.clone() };
        assert!(!authenticates(&tcp_beside.config().unwrap(), &tcp_beside));
        std::fs::remove_dir_all(&dir).unwrap();
    }

    #[test]
    fn the_shipped_secure_example_parses() {
        let example = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../../deploy/bridge/zenoh-secure.json5");
        let secure = ZenohArgs { zenoh_config: Some(example), ..args(Mode::Peer, &[], &["tcp/127.0.0.1:7447"], false) };
        let config = secure.config().unwrap();
        assert_eq!(config.get_json("transport/auth/usrpwd/user").unwrap(), "\"lab-pc\"");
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
