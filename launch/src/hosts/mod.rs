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
    if !endpoint.starts_with("tcp/") || !endpoint[4..].contains(':') {
        return Err(format!(
            "--hosts: endpoint `{endpoint}` of `{name}` is not tcp/ADDR:PORT"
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

/// A Zenoh peer that listens on `listen` and/or connects to `connect`: no multicast scouting and
/// no connection to a peer learned by gossip (the topology is the one given), a short lease so a dead host is noticed, and a
/// connection that must succeed within [`CONNECT_TIMEOUT_MS`].
pub(crate) fn zenoh_config(
    listen: Option<&str>,
    connect: &[&str],
) -> anyhow::Result<zenoh::Config> {
    let mut c = zenoh::Config::default();
    let mut set = |key: &str, value: String| {
        c.insert_json5(key, &value)
            .map_err(|e| anyhow::anyhow!("zenoh config {key}: {e}"))
    };
    set("mode", "\"peer\"".into())?;
    set("scouting/multicast/enabled", "false".into())?;
    set("scouting/gossip/autoconnect", "[]".into())?;
    set("transport/link/tx/lease", LEASE_MS.to_string())?;
    set("transport/link/tx/keep_alive", "4".into())?;
    if let Some(l) = listen {
        set("listen/endpoints", serde_json::to_string(&[l])?)?;
    }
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
    fn a_host_is_a_name_and_a_tcp_endpoint() {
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
            "a b=tcp/x:1",
        ] {
            assert!(parse_host(bad).is_err(), "{bad}");
        }
        assert!(parse_host("launcher=tcp/1.2.3.4:5").is_err());
        for good in ["node-1=tcp/1.2.3.4:5", "rack_2=tcp/1.2.3.4:5"] {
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
