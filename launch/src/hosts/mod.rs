//! One swarm across machines: iceoryx2 shared memory inside a host, Zenoh between hosts.
//!
//! A machine that is to fly hunters runs `swarmhunt host --listen tcp/ADDR:PORT`; the launcher,
//! given `--hosts NAME=tcp/ADDR:PORT,...`, connects to each (peer to peer, explicit endpoints, no
//! scouting, no router), asks it to start the hunters placed on it, and runs a bridge:
//!
//! - the launcher is the hub: every host talks only to it, so no host needs to reach another;
//! - each end's bridge reads the topics whose writers are on its side and readers on the other
//!   and sends them as one batch of frames per pass, in an order that keeps cause before effect
//!   (the tick last on the way out, the commands last on the way back): what a process published
//!   before the message that lets the others go on is delivered before it, so lockstep stays
//!   byte-identical to one host;
//! - liveness: each bridge holds a Zenoh liveliness token for every local agent whose iceoryx2
//!   node is alive, and stands in for every remote agent whose token is there with a node of its
//!   name; a remote death, a dead host or a cut link (after the Zenoh lease, [`LEASE_MS`]) takes the
//!   stand-in away, and the usual node-state checks see the agent dead.
//!
//! - `wire`: keys, control messages, frames;
//! - `bridge`: the bridge loop, the same on both ends;
//! - `host`: `swarmhunt host`, the per-host agent;
//! - `remote`: the launcher's side (connect, start, supervise remote hunters).
//!
//! Links are `tcp/` (trusted networks) or `quic/` (TLS 1.3, certificates from `--zenoh-config`,
//! [`ZenohBase`]); not `tls/`, whose links drop under the bridge's load in Zenoh 1.10.
//!
//! Zenoh lives here only: `shared/`, `world/` and `agents/` know iceoryx2 alone.

pub(crate) mod bridge;
pub mod host;
pub(crate) mod remote;
pub(crate) mod wire;

use std::collections::BTreeMap;

use anyhow::{Context, bail};

/// The Zenoh link lease: a host that stops answering is declared gone after this long (ms).
pub const LEASE_MS: u64 = 1000;

/// How long the launcher waits for a host to answer at the start (ms).
const CONNECT_TIMEOUT_MS: u64 = 3000;

/// One machine of `--hosts`: its name (used in `--place`) and its Zenoh endpoint.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct HostSpec {
    pub name: String,
    pub endpoint: String,
}

/// Parses `NAME=tcp/ADDR:PORT`.
pub fn parse_host(spec: &str) -> Result<HostSpec, String> {
    let (name, endpoint) = spec
        .split_once('=')
        .ok_or_else(|| format!("--hosts: `{spec}` is not NAME=tcp/ADDR:PORT"))?;
    let name_ok = !name.is_empty()
        && name != wire::LAUNCHER
        && name
            .chars()
            .all(|c| c.is_ascii_alphanumeric() || c == '-' || c == '_');
    if !name_ok {
        return Err(format!(
            "--hosts: host name `{name}` must be letters, digits, `-` or `_` (and not `launcher`)"
        ));
    }
    if endpoint.starts_with("tls/") {
        return Err(format!(
            "--hosts: `{endpoint}` of `{name}`: tls/ links drop under load in this Zenoh (1.10); \
             use quic/ADDR:PORT, TLS 1.3 with the same certificates"
        ));
    }
    let address = endpoint
        .strip_prefix("tcp/")
        .or_else(|| endpoint.strip_prefix("quic/"));
    if !address.is_some_and(|a| a.contains(':')) {
        return Err(format!(
            "--hosts: endpoint `{endpoint}` of `{name}` is not tcp/ADDR:PORT or quic/ADDR:PORT"
        ));
    }
    Ok(HostSpec {
        name: name.to_string(),
        endpoint: endpoint.to_string(),
    })
}

/// Where each hunter runs: `None` with the launcher, `Some(h)` on `hosts[h]`.
pub type Placement = Vec<Option<usize>>;

/// The placement of `hunters` on the launcher and `hosts`: `--place` entries
/// (`hunter-0..3@NAME`, `hunter-5@NAME`, ranges inclusive) first; without any, the hunters are
/// spread evenly over the launcher and the hosts in contiguous blocks, the launcher's first.
pub fn place(hunters: usize, hosts: &[HostSpec], places: &[String]) -> Result<Placement, String> {
    if places.is_empty() {
        let ends = hosts.len() + 1;
        return Ok((0..hunters)
            .map(|i| match i * ends / hunters.max(1) {
                0 => None,
                h => Some(h - 1),
            })
            .collect());
    }
    let by_name: BTreeMap<&str, usize> = hosts
        .iter()
        .enumerate()
        .map(|(i, h)| (h.name.as_str(), i))
        .collect();
    let mut out = vec![None; hunters];
    for p in places {
        let bad = || format!("--place: `{p}` is not hunter-I@HOST or hunter-I..J@HOST");
        let (who, host) = p.split_once('@').ok_or_else(bad)?;
        let &h = by_name
            .get(host)
            .ok_or_else(|| format!("--place: `{p}`: no host `{host}` in --hosts"))?;
        let range = who.strip_prefix("hunter-").ok_or_else(bad)?;
        let (a, b) = match range.split_once("..") {
            Some((a, b)) => (a, b),
            None => (range, range),
        };
        let a: usize = a.parse().map_err(|_| bad())?;
        let b: usize = b.parse().map_err(|_| bad())?;
        if a > b || b >= hunters {
            return Err(format!(
                "--place: `{p}`: the scenario has hunters 0..{}",
                hunters.saturating_sub(1)
            ));
        }
        for slot in &mut out[a..=b] {
            *slot = Some(h);
        }
    }
    Ok(out)
}

/// The hunters placed on host `h`.
pub fn hunters_on(placement: &Placement, h: usize) -> Vec<usize> {
    (0..placement.len())
        .filter(|&i| placement[i] == Some(h))
        .collect()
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

/// Opens a Zenoh session.
pub(crate) fn open_session(config: zenoh::Config) -> anyhow::Result<zenoh::Session> {
    use zenoh::Wait;
    zenoh::open(config)
        .wait()
        .map_err(|e| anyhow::anyhow!("{e}"))
}

/// A Zenoh result as an anyhow one.
pub(crate) fn z<T>(r: zenoh::Result<T>) -> anyhow::Result<T> {
    r.map_err(|e| anyhow::anyhow!("{e}"))
}

/// Checks a placement against the scenario (so a bad `--place` fails before anything starts).
pub fn check_placement(placement: &Placement, hosts: &[HostSpec]) -> anyhow::Result<()> {
    for (h, host) in hosts.iter().enumerate() {
        if hunters_on(placement, h).is_empty() {
            bail!("--hosts: host `{}` has no hunter placed on it", host.name);
        }
    }
    Ok(())
}

/// Names the host whose start failed.
pub(crate) fn at_host<T>(r: anyhow::Result<T>, host: &HostSpec) -> anyhow::Result<T> {
    r.with_context(|| format!("host `{}` ({})", host.name, host.endpoint))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn hosts(names: &[&str]) -> Vec<HostSpec> {
        names
            .iter()
            .enumerate()
            .map(|(i, n)| HostSpec {
                name: n.to_string(),
                endpoint: format!("tcp/10.0.0.{i}:7447"),
            })
            .collect()
    }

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
    fn a_host_is_a_name_and_a_tcp_or_quic_endpoint() {
        assert_eq!(
            parse_host("b=tcp/10.1.2.3:7447"),
            Ok(HostSpec {
                name: "b".into(),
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
        ] {
            assert!(parse_host(bad).is_err(), "{bad}");
        }
        assert!(parse_host("launcher=tcp/1.2.3.4:5").is_err());
        for good in [
            "node-1=tcp/1.2.3.4:5",
            "rack_2=tcp/1.2.3.4:5",
            "c=quic/10.0.0.7:7447",
        ] {
            assert!(parse_host(good).is_ok(), "{good}");
        }
    }

    #[test]
    fn a_host_without_hunters_is_refused() {
        let h = hosts(&["b", "c"]);
        let p = place(4, &h, &["hunter-0..1@b".into()]).unwrap();
        let e = check_placement(&p, &h).expect_err("c has none");
        assert!(e.to_string().contains("`c`"), "{e}");
        let p = place(4, &h, &["hunter-0@b".into(), "hunter-1@c".into()]).unwrap();
        assert!(check_placement(&p, &h).is_ok());
    }

    #[test]
    fn hunters_spread_evenly_with_the_launchers_first() {
        let p = place(12, &hosts(&["b", "c"]), &[]).unwrap();
        assert_eq!(hunters_on(&p, 0), (4..8).collect::<Vec<_>>());
        assert_eq!(hunters_on(&p, 1), (8..12).collect::<Vec<_>>());
        assert!(p[..4].iter().all(Option::is_none));
        let p = place(4, &hosts(&["b"]), &[]).unwrap();
        assert_eq!(p, vec![None, None, Some(0), Some(0)]);
    }

    #[test]
    fn place_puts_ranges_on_named_hosts() {
        let h = hosts(&["b", "c"]);
        let p = place(6, &h, &["hunter-0..1@c".into(), "hunter-4@b".into()]).unwrap();
        assert_eq!(p, vec![Some(1), Some(1), None, None, Some(0), None]);
        for bad in [
            "hunter-0@x",
            "hunter-9@b",
            "h-0@b",
            "hunter-3..1@b",
            "hunter-0",
        ] {
            assert!(place(6, &h, &[bad.into()]).is_err(), "{bad}");
        }
    }
}
