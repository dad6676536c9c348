//! One swarm across machines: iceoryx2 shared memory inside a host, Zenoh between hosts.
//!
//! A machine that is to run agents runs `swarmhunt host --listen tcp/ADDR:PORT`; the launcher,
//! given `--hosts NAME=tcp/ADDR:PORT,...`, connects to each (peer to peer, explicit endpoints, no
//! scouting, no router), asks it to start the agents placed on it (hunters, and the world or the
//! coordinator when `--place` says so), and runs a bridge:
//!
//! - the launcher is the hub: every host talks only to it, so no host needs to reach another;
//!   what one host sends that another reads, the hub passes on in the order it came;
//! - each end's bridge reads the topics whose writers are on its side and readers elsewhere
//!   and sends them as one batch of frames per pass, in an order that keeps cause before effect:
//!   from the world's end the tick last, from the others the commands and the assignment last
//!   ([`Placement::sends_last`]). What a process published before the message that lets the
//!   others go on is delivered before it, so lockstep stays byte-identical to one host;
//! - liveness: each bridge holds a Zenoh liveliness token, on each link, for every agent alive
//!   on its side of that link (the hub's stand-ins for other hosts' agents included), and stands
//!   in for every agent whose token is there with a node of its name; a remote death, a dead
//!   host or a cut link (after the Zenoh lease, [`LEASE_MS`]) takes the stand-in away, and the
//!   usual node-state checks see the agent dead.
//!
//! - `wire`: keys, control messages, frames;
//! - `bridge`: the bridge loop, the same on both ends;
//! - `host`: `swarmhunt host`, the per-host agent;
//! - `placement`: where each agent runs, and which channels each end sends, takes and
//!   passes on;
//! - `remote`: the launcher's side (connect, start, supervise remote agents).
//!
//! Links are `tcp/` (trusted networks) or `quic/` (TLS 1.3, certificates from `--zenoh-config`,
//! [`ZenohBase`]); not `tls/`, whose links drop under the bridge's load in Zenoh 1.10.
//!
//! Zenoh lives here only: `shared/`, `world/` and `agents/` know iceoryx2 alone.

pub(crate) mod bridge;
pub mod host;
mod placement;
pub(crate) mod remote;
pub mod wire;

pub use placement::{End, Placement, check_placement, place};

use anyhow::Context;

/// The Zenoh link lease: a host that stops answering is declared gone after this long (ms).
pub const LEASE_MS: u64 = 1000;

/// How long the launcher waits for a host to answer at the start (ms).
const CONNECT_TIMEOUT_MS: u64 = 3000;

/// A host's name, in `--hosts` and `--place` and in the Zenoh keys of a run: the strict form of
/// [`swarmhunt_shared::name`] (it arrives over the network in a start request), and not
/// `launcher`, the hub's own name in keys.
#[derive(
    Debug, Clone, PartialEq, Eq, PartialOrd, Ord, Hash, serde::Serialize, serde::Deserialize,
)]
#[serde(try_from = "String", into = "String")]
pub struct HostName(String);

impl HostName {
    pub fn as_str(&self) -> &str {
        &self.0
    }
}

impl std::str::FromStr for HostName {
    type Err = String;

    fn from_str(name: &str) -> Result<Self, String> {
        swarmhunt_shared::name::check_name("host name", name).map_err(|e| e.to_string())?;
        if name == wire::LAUNCHER {
            return Err(format!("host name `{name}` is the launcher's own"));
        }
        Ok(Self(name.to_string()))
    }
}

impl TryFrom<String> for HostName {
    type Error = String;

    fn try_from(name: String) -> Result<Self, String> {
        name.parse()
    }
}

impl From<HostName> for String {
    fn from(name: HostName) -> String {
        name.0
    }
}

impl std::fmt::Display for HostName {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(&self.0)
    }
}

/// One machine of `--hosts`: its name (used in `--place`) and its Zenoh endpoint.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct HostSpec {
    pub name: HostName,
    pub endpoint: String,
}

/// Parses `NAME=tcp/ADDR:PORT`.
pub fn parse_host(spec: &str) -> Result<HostSpec, String> {
    let (name, endpoint) = spec
        .split_once('=')
        .ok_or_else(|| format!("--hosts: `{spec}` is not NAME=tcp/ADDR:PORT"))?;
    let name: HostName = name.parse().map_err(|e| format!("--hosts: {e}"))?;
    if endpoint.starts_with("tls/") {
        return Err(format!(
            "--hosts: `{endpoint}` of `{name}`: tls/ links drop under load in this Zenoh (1.10); \
             use quic/ADDR:PORT, TLS 1.3 with the same certificates"
        ));
    }
    let address = endpoint
        .strip_prefix("tcp/")
        .or_else(|| endpoint.strip_prefix("quic/"));
    let Some((_, port)) = address.and_then(|a| a.rsplit_once(':')) else {
        return Err(format!(
            "--hosts: endpoint `{endpoint}` of `{name}` is not tcp/ADDR:PORT or quic/ADDR:PORT"
        ));
    };
    let port = port.split(['#', '?']).next().unwrap_or(port);
    if port.parse::<u16>().is_err() {
        return Err(format!(
            "--hosts: endpoint `{endpoint}` of `{name}`: `{port}` is not a port (0 to 65535)"
        ));
    }
    Ok(HostSpec {
        name,
        endpoint: endpoint.to_string(),
    })
}

/// The address of a `tcp/` endpoint that is not a loopback one (where a host that listens is
/// reachable from other machines, unencrypted and unauthenticated); `None` for loopback and
/// for `quic/`. A name is resolved: `localhost` is loopback, a name that resolves to nothing
/// counts as exposed.
pub fn exposed_tcp_address(endpoint: &str) -> Option<String> {
    use std::net::ToSocketAddrs;
    let address = endpoint.strip_prefix("tcp/")?;
    // Zenoh's endpoint may carry metadata (`#...`) or a config (`?...`) after the address.
    let address = address.split(['#', '?']).next().unwrap_or(address);
    // The host alone: a bad port is Zenoh's to refuse, it does not make loopback public.
    let host = address.rsplit_once(':').map_or(address, |(h, _)| h);
    let bare = host.trim_start_matches('[').trim_end_matches(']');
    let loopback = match bare.parse::<std::net::IpAddr>() {
        Ok(ip) => ip.is_loopback(),
        Err(_) => {
            let resolved: Vec<std::net::SocketAddr> = (bare, 0)
                .to_socket_addrs()
                .map(Iterator::collect)
                .unwrap_or_default();
            !resolved.is_empty() && resolved.iter().all(|a| a.ip().is_loopback())
        }
    };
    (!loopback).then(|| host.to_string())
}

/// Zenoh settings from `--zenoh-config FILE` (Zenoh's own JSON5 format): TLS certificates,
/// authentication, buffer sizes. Every session of a run starts from them; the settings that
/// make swarmhunt's topology (mode, scouting, lease, endpoints) are put on top.
#[derive(Debug, Clone, Default)]
pub struct ZenohBase(Option<zenoh::Config>);

impl ZenohBase {
    /// The settings of `--zenoh-config`, or none.
    pub fn from_flag(path: Option<&std::path::Path>) -> Result<Self, String> {
        path.map_or(Ok(Self::default()), Self::load)
    }

    /// Reads `path`; an error is one line naming the file and the reason.
    pub fn load(path: &std::path::Path) -> Result<Self, String> {
        if !path.is_file() {
            return Err(format!("--zenoh-config: {}: no such file", path.display()));
        }
        let c = zenoh::Config::from_file(path)
            .map_err(|e| format!("--zenoh-config: {}: {}", path.display(), one_line(&e)))?;
        Ok(Self(Some(c)))
    }

    /// Whether a file was given.
    pub fn given(&self) -> bool {
        self.0.is_some()
    }

    /// Whether whoever connects must give a user name and password (Zenoh's `usrpwd`
    /// authentication, with a dictionary of them on this end).
    pub fn requires_password(&self) -> bool {
        self.0.as_ref().is_some_and(|c| {
            c.get_json("transport/auth/usrpwd/dictionary_file")
                .is_ok_and(|v| v != "null" && v != "\"\"")
        })
    }
}

/// A Zenoh error as one line: its parser's messages span lines, and every message ends with the
/// source location inside Zenoh (" at /…/zenoh-config-…/src/lib.rs:1484."), of no use to a user.
fn one_line(e: &impl std::fmt::Display) -> String {
    let text = e.to_string();
    let text = text
        .rsplit_once(" at /")
        .map_or(text.as_str(), |(head, _)| head);
    text.split_whitespace().collect::<Vec<_>>().join(" ")
}

/// A Zenoh error in our words, on one line: what a connection or a listener that failed means
/// to a user, the rest as Zenoh says it without its source location.
fn in_our_words(e: &impl std::fmt::Display) -> String {
    let text = one_line(e);
    if text.starts_with("Unable to connect to any of") {
        return format!(
            "nothing answered within {} s (is `swarmhunt host` listening there, and can this \
             machine reach it?)",
            CONNECT_TIMEOUT_MS / 1000
        );
    }
    match text.strip_prefix("Unable to open listener ") {
        Some(rest) => rest
            .split_once(": ")
            .map_or(rest, |(_, why)| why)
            .trim_end_matches('.')
            .to_string(),
        None => text.trim_end_matches('.').to_string(),
    }
}

/// Refuses a `quic/` endpoint without `--zenoh-config`: QUIC is TLS 1.3 and needs
/// certificates, and Zenoh's own error for a missing one comes late and says little.
pub fn check_certificates(endpoint: &str, base: &ZenohBase, flag: &str) -> Result<(), String> {
    if endpoint.starts_with("quic/") && !base.given() {
        return Err(format!(
            "{flag}: `{endpoint}` is QUIC (TLS): give its certificates with --zenoh-config FILE"
        ));
    }
    Ok(())
}

/// A Zenoh peer that listens on `listen` and/or connects to `connect`, from `base`: no
/// multicast scouting and no connection to a peer learned by gossip (the topology is the one
/// given), a short lease so a dead host is noticed, and a connection that must succeed within
/// [`CONNECT_TIMEOUT_MS`].
pub(crate) fn zenoh_config(
    base: &ZenohBase,
    listen: Option<&str>,
    connect: &[&str],
) -> anyhow::Result<zenoh::Config> {
    let mut c = base.0.clone().unwrap_or_default();
    let mut set = |key: &str, value: String| {
        c.insert_json5(key, &value)
            .map_err(|e| anyhow::anyhow!("zenoh config {key}: {e}"))
    };
    set("mode", "\"peer\"".into())?;
    set("scouting/multicast/enabled", "false".into())?;
    set("scouting/gossip/autoconnect", "[]".into())?;
    set("transport/link/tx/lease", LEASE_MS.to_string())?;
    set("transport/link/tx/keep_alive", "4".into())?;
    // A peer listens on tcp/[::]:0 unless told otherwise: the launcher only connects, so it
    // opens no port at all.
    let listen: Vec<&str> = listen.into_iter().collect();
    set("listen/endpoints", serde_json::to_string(&listen)?)?;
    if !connect.is_empty() {
        set("connect/endpoints", serde_json::to_string(connect)?)?;
        set("connect/timeout_ms", CONNECT_TIMEOUT_MS.to_string())?;
        set("connect/exit_on_failure", "true".into())?;
    }
    Ok(c)
}

/// The largest message a host takes (bytes): a start request (its scenario is at most
/// [`MAX_SCENARIO_BYTES`]) or a batch of frames (at most [`bridge::MAX_BATCH_BYTES`]), with room
/// to spare. Zenoh's own default is 1 GiB, which lets one request take a host's memory.
pub const MAX_HOST_MESSAGE_BYTES: usize = 4 << 20;

/// The largest resolved scenario (TOML) a launcher sends a host.
pub const MAX_SCENARIO_BYTES: usize = 1 << 20;

/// How long a host waits for a connection's Zenoh handshake (ms); Zenoh's default is 10 s.
/// With [`ACCEPT_PENDING`], sockets that connect and say nothing cannot keep a launcher out:
/// it would take more than a thousand of them, opened anew every two seconds.
const ACCEPT_TIMEOUT_MS: u64 = 2000;
const ACCEPT_PENDING: usize = 1024;

/// Sessions a host keeps at once (Zenoh's default is 1000): a launcher needs one.
const MAX_SESSIONS: usize = 64;

/// What a host's session limits, where `--zenoh-config` does not set its own: the size of a
/// message, the handshakes that may wait and how long, the sessions.
fn host_limits(c: &mut zenoh::Config, base: &ZenohBase) -> anyhow::Result<()> {
    let limits = [
        (
            "transport/link/rx/max_message_size",
            MAX_HOST_MESSAGE_BYTES.to_string(),
        ),
        (
            "transport/unicast/accept_timeout",
            ACCEPT_TIMEOUT_MS.to_string(),
        ),
        (
            "transport/unicast/accept_pending",
            ACCEPT_PENDING.to_string(),
        ),
        ("transport/unicast/max_sessions", MAX_SESSIONS.to_string()),
    ];
    let defaults = zenoh::Config::default();
    for (key, value) in limits {
        let given = base.0.as_ref().and_then(|b| b.get_json(key).ok());
        if given.is_some_and(|g| Some(g) != defaults.get_json(key).ok()) {
            continue;
        }
        c.insert_json5(key, &value)
            .map_err(|e| anyhow::anyhow!("zenoh config {key}: {e}"))?;
    }
    Ok(())
}

/// The configuration of a host that listens on `listen`: [`zenoh_config`] with the host's
/// limits.
pub(crate) fn host_config(base: &ZenohBase, listen: &str) -> anyhow::Result<zenoh::Config> {
    let mut c = zenoh_config(base, Some(listen), &[])?;
    host_limits(&mut c, base)?;
    Ok(c)
}

/// A warning about what arrives from the network, said at most once per [`Throttle::EVERY`]:
/// a peer that floods a host with garbage must not flood its log too. The first of a burst is
/// said at once; the rest are counted and their number said with the next one.
#[derive(Debug, Default)]
pub(crate) struct Throttle {
    last: Option<std::time::Instant>,
    held: u64,
}

impl Throttle {
    const EVERY: std::time::Duration = std::time::Duration::from_secs(1);

    /// The line to log now, if one is due: `what`, and how many were held back before it.
    pub fn pass(&mut self, what: impl FnOnce() -> String) -> Option<String> {
        let now = std::time::Instant::now();
        if self
            .last
            .is_some_and(|t| now.duration_since(t) < Self::EVERY)
        {
            self.held += 1;
            return None;
        }
        self.last = Some(now);
        let held = std::mem::take(&mut self.held);
        Some(match held {
            0 => what(),
            n => format!("{} ({n} more like it not shown)", what()),
        })
    }

    /// Logs `what` as a warning if one is due.
    pub fn warn(&mut self, what: impl FnOnce() -> String) {
        if let Some(line) = self.pass(what) {
            tracing::warn!("{line}");
        }
    }
}

/// Text that came from another machine (a refusal's reason, say), made safe to print: one line,
/// no control characters, at most `max` characters.
pub(crate) fn printable(text: &str, max: usize) -> String {
    let mut out: String = text
        .chars()
        .map(|c| if c.is_control() { ' ' } else { c })
        .take(max)
        .collect();
    if text.chars().count() > max {
        out.push('…');
    }
    out
}

/// Opens a Zenoh session.
pub(crate) fn open_session(config: zenoh::Config) -> anyhow::Result<zenoh::Session> {
    use zenoh::Wait;
    zenoh::open(config)
        .wait()
        .map_err(|e| anyhow::anyhow!(in_our_words(&e)))
}

/// A Zenoh result as an anyhow one, its error in our words.
pub(crate) fn z<T>(r: zenoh::Result<T>) -> anyhow::Result<T> {
    r.map_err(|e| anyhow::anyhow!(in_our_words(&e)))
}

/// Names the host whose start failed.
pub(crate) fn at_host<T>(r: anyhow::Result<T>, host: &HostSpec) -> anyhow::Result<T> {
    r.with_context(|| format!("host `{}` ({})", host.name, host.endpoint))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_zenoh_config_error_is_one_line_without_zenohs_source_location() {
        let dir = std::env::temp_dir().join(format!("swarmhunt-zcfg-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let (typo, broken) = (dir.join("typo.json5"), dir.join("broken.json5"));
        std::fs::write(&typo, "{ transport: { lnk: {} } }").unwrap();
        std::fs::write(&broken, "{ transport:\n").unwrap();
        for (file, says) in [(&typo, "unknown field `lnk`"), (&broken, "expected")] {
            let e = ZenohBase::load(file).unwrap_err();
            assert!(
                e.contains(says) && e.contains(&*file.to_string_lossy()),
                "{e}"
            );
            assert!(!e.contains('\n') && !e.contains(".rs:"), "{e}");
        }
        let missing = ZenohBase::load(&dir.join("none.json5")).unwrap_err();
        assert!(missing.contains("no such file"), "{missing}");
        assert!(ZenohBase::from_flag(None).is_ok_and(|b| !b.given()));
        assert!(ZenohBase::from_flag(Some(&typo)).is_err());
        let good = dir.join("good.json5");
        std::fs::write(
            &good,
            "{ transport: { link: { tls: { enable_mtls: true } } } }",
        )
        .unwrap();
        let given = ZenohBase::from_flag(Some(&good)).unwrap();
        assert!(given.given());
        assert!(check_certificates("quic/1.2.3.4:5", &given, "--hosts").is_ok());
        assert_eq!(
            check_certificates("quic/1.2.3.4:5", &ZenohBase::default(), "--hosts")
                .map_err(|e| e.contains("--zenoh-config")),
            Err(true)
        );
        assert!(check_certificates("tcp/1.2.3.4:5", &ZenohBase::default(), "--hosts").is_ok());
        std::fs::remove_dir_all(&dir).unwrap();
    }

    #[test]
    fn zenohs_errors_are_said_in_our_words_without_source_paths() {
        let connect = "Unable to connect to any of [Single(tcp/127.0.0.1:1)]. Timeout! at \
                       /root/.cargo/registry/src/x/zenoh-1.10.2/src/net/runtime/orchestrator.rs:388.";
        let said = in_our_words(&connect);
        assert!(said.starts_with("nothing answered within 3 s"), "{said}");
        let listen = "Unable to open listener tcp/999.1.1.1:7447: failed to lookup address \
                      information: Name or service not known at /root/.cargo/registry/src/x/\
                      zenoh-link-commons-1.10.2/src/lib.rs:62.";
        assert_eq!(
            in_our_words(&listen),
            "failed to lookup address information: Name or service not known"
        );
        assert_eq!(
            in_our_words(&"Other trouble at /a/b.rs:1."),
            "Other trouble"
        );
    }

    #[test]
    fn tcp_beyond_loopback_is_exposed_and_loopback_or_quic_is_not() {
        // A bad port does not make loopback public: Zenoh refuses the port.
        assert_eq!(exposed_tcp_address("tcp/127.0.0.1:99999"), None);
        assert_eq!(exposed_tcp_address("tcp/127.0.0.1:7447#iface=lo"), None);
        for private in ["tcp/127.0.0.1:7447", "tcp/[::1]:7447", "tcp/localhost:7447"] {
            assert_eq!(exposed_tcp_address(private), None, "{private}");
        }
        for quic in ["quic/10.0.0.7:7447", "quic/0.0.0.0:1"] {
            assert_eq!(exposed_tcp_address(quic), None, "{quic}");
        }
        assert_eq!(
            exposed_tcp_address("tcp/0.0.0.0:7447").as_deref(),
            Some("0.0.0.0")
        );
        assert_eq!(
            exposed_tcp_address("tcp/10.1.2.3:7447").as_deref(),
            Some("10.1.2.3")
        );
        assert_eq!(
            exposed_tcp_address("tcp/[::]:7447").as_deref(),
            Some("[::]")
        );
    }

    #[test]
    fn a_password_is_required_only_with_a_dictionary() {
        let dir = std::env::temp_dir().join(format!("swarmhunt-usrpwd-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let (host, launcher) = (dir.join("host.json5"), dir.join("launcher.json5"));
        let dict = dir.join("users.txt");
        std::fs::write(&dict, "launcher:secret\n").unwrap();
        std::fs::write(
            &host,
            format!(
                "{{ transport: {{ auth: {{ usrpwd: {{ dictionary_file: \"{}\" }} }} }} }}",
                dict.display()
            ),
        )
        .unwrap();
        std::fs::write(
            &launcher,
            "{ transport: { auth: { usrpwd: { user: \"launcher\", password: \"secret\" } } } }",
        )
        .unwrap();
        assert!(ZenohBase::load(&host).unwrap().requires_password());
        assert!(!ZenohBase::load(&launcher).unwrap().requires_password());
        assert!(!ZenohBase::default().requires_password());
        std::fs::remove_dir_all(&dir).unwrap();
    }

    #[test]
    fn a_throttle_says_the_first_and_counts_the_rest() {
        let mut t = Throttle::default();
        assert_eq!(t.pass(|| "bad".into()).as_deref(), Some("bad"));
        for _ in 0..1000 {
            assert_eq!(t.pass(|| "bad".into()), None);
        }
        t.last = t.last.map(|l| l - Throttle::EVERY);
        assert_eq!(
            t.pass(|| "bad".into()).as_deref(),
            Some("bad (1000 more like it not shown)")
        );
        assert_eq!(t.pass(|| "bad".into()), None);
    }

    #[test]
    fn text_from_another_machine_is_printed_on_one_line_and_short() {
        assert_eq!(printable("a\nb\u{1b}[31m", 100), "a b [31m");
        assert_eq!(printable("abcdef", 3), "abc…");
        assert_eq!(printable("abc", 3), "abc");
    }

    #[test]
    fn a_host_is_a_name_and_a_tcp_or_quic_endpoint() {
        assert_eq!(
            parse_host("b=tcp/10.1.2.3:7447"),
            Ok(HostSpec {
                name: "b".parse().unwrap(),
                endpoint: "tcp/10.1.2.3:7447".into()
            })
        );
        for bad in [
            "b",
            "=tcp/1.2.3.4:1",
            "b=udp/1.2.3.4:1",
            "b=tcp/1.2.3.4",
            "b=quic/1.2.3.4",
            "b=tls/1.2.3.4:5",
            "a b=tcp/x:1",
            "../b=tcp/1.2.3.4:5",
            "b*=tcp/1.2.3.4:5",
            "b/c=tcp/1.2.3.4:5",
            "b=tcp/127.0.0.1:99999",
            "b=tcp/127.0.0.1:port",
        ] {
            assert!(parse_host(bad).is_err(), "{bad}");
        }
        assert_eq!(
            parse_host("b=tcp/127.0.0.1:99999").map(|h| h.endpoint),
            Err("--hosts: endpoint `tcp/127.0.0.1:99999` of `b`: `99999` is not a port (0 to 65535)".into())
        );
        assert!(parse_host("launcher=tcp/1.2.3.4:5").is_err());
        for good in [
            "node-1=tcp/1.2.3.4:5",
            "rack_2=tcp/1.2.3.4:5",
            "c=quic/10.0.0.7:7447",
            "d=tcp/[::1]:7447",
            "e=tcp/127.0.0.1:7447#iface=lo",
        ] {
            assert!(parse_host(good).is_ok(), "{good}");
        }
    }
}
