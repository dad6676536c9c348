//! A start request, checked whole before anything is made of it, and the claim on a taken
//! run's files on this host, which removes them on every way out.

use anyhow::Context;
use swarmhunt_shared::ipc::{RunIpc, RunLock, wire_fingerprint};
use swarmhunt_shared::{RunId, Scenario};

use crate::hosts::wire::{self, Start};
use crate::hosts::{MAX_HOST_MESSAGE_BYTES, MAX_SCENARIO_BYTES, printable};

/// A start request as it came, and its scenario: checked whole (its form, the build, the
/// placement and the scenario) before anything is made of it; the reason, in one line, if it
/// is refused.
pub(super) fn parse_start(body: Option<&[u8]>) -> Result<(Start, Scenario), String> {
    let body = body.ok_or("a start request without a body")?;
    if body.len() > MAX_HOST_MESSAGE_BYTES {
        return Err(format!("a start request of {} bytes", body.len()));
    }
    let start: Start = serde_json::from_slice(body)
        // serde names an unknown key as it decoded it, escapes and all: a `\n` in a key would
        // otherwise end the refusal's line.
        .map_err(|e| {
            format!(
                "a start request that does not parse: {}",
                printable(&e.to_string(), 300)
            )
        })?;
    if let Some(reason) = refusal(&start) {
        return Err(reason);
    }
    if start.scenario.len() > MAX_SCENARIO_BYTES {
        return Err(format!("a scenario of {} bytes", start.scenario.len()));
    }
    let cfg = swarmhunt_shared::scenario::parse(&start.scenario, "<scenario from launcher>")
        .map_err(|e| format!("the scenario: {}", printable(&e.to_string(), 300)))?;
    let placed = start.placement.hunters.len();
    if cfg.hunters.len() != placed {
        return Err(format!(
            "the scenario has {} hunters, the placement {placed}",
            cfg.hunters.len()
        ));
    }
    Ok((start, cfg))
}

/// Why this host cannot take `s`, if it cannot.
fn refusal(s: &Start) -> Option<String> {
    let here = wire_fingerprint();
    if s.protocol != wire::PROTOCOL {
        return Some(format!(
            "protocol {} from the launcher, {} here",
            s.protocol,
            wire::PROTOCOL
        ));
    }
    if s.fingerprint != here {
        return Some(format!(
            "message layout differs: launcher `{}`, host `{here}` (architecture, byte order or build)",
            printable(&s.fingerprint, 120)
        ));
    }
    if s.version != env!("CARGO_PKG_VERSION") {
        return Some(format!(
            "swarmhunt {} on the launcher, {} here",
            printable(&s.version, 40),
            env!("CARGO_PKG_VERSION")
        ));
    }
    if let Err(e) = local_run_id(s) {
        return Some(e.to_string());
    }
    let p = &s.placement;
    let n = p.hunters.len();
    if n == 0 || n > swarmhunt_shared::scenario::MAX_HUNTERS {
        return Some(format!("a run of {n} hunters"));
    }
    p.on(Some(s.slot)).is_empty().then(|| {
        format!(
            "no agent of the run is placed on this host (slot {})",
            s.slot
        )
    })
}

/// This host's own id for its part of the run: `<run id>h<slot>`, so hosts that share one
/// machine (network namespaces in the tests) never share a shared-memory namespace.
pub(super) fn local_run_id(s: &Start) -> Result<RunId, swarmhunt_shared::name::NameError> {
    s.run_id.with_suffix(&format!("h{}", s.slot))
}

/// A run's files on this host, owned: the shared memory, root and scratch folder under its
/// own run id, and its lock. Taking the lock comes first; whatever the run made goes when this
/// is dropped, on every path out of a start or a run.
#[derive(Debug)]
pub(super) struct Claim {
    pub(super) local: RunIpc,
    _lock: RunLock,
}

impl Claim {
    /// Takes the lock of `local` (refused if another process holds it: a live run), then
    /// clears what a dead run of that id left.
    pub(super) fn take(local: RunIpc) -> anyhow::Result<Self> {
        let lock = local
            .lock()
            .context("the run's id is in use on this host by a live run")?;
        let claim = Self { local, _lock: lock };
        claim
            .local
            .remove_resources()
            .context("cannot clear a dead run's files")?;
        Ok(claim)
    }
}

impl Drop for Claim {
    fn drop(&mut self) {
        // Every process of the run is gone by now: the bridge is stopped, the children reaped.
        let _ = self.local.remove_all();
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::hosts::Placement;
    use crate::hosts::wire::Control;

    fn start() -> Start {
        Start {
            protocol: wire::PROTOCOL,
            fingerprint: wire_fingerprint(),
            version: env!("CARGO_PKG_VERSION").into(),
            run_id: "r1".parse().unwrap(),
            host: "b".parse().unwrap(),
            slot: 0,
            placement: Placement {
                world: None,
                coordinator: None,
                hunters: vec![None, None, Some(0), Some(0)],
            },
            deadline_ms: 5000,
            origin_ns: 0,
            scenario: swarmhunt_shared::scenario::load("scenario2")
                .unwrap()
                .to_toml(),
            clock_offset_ns: 0,
        }
    }

    /// A valid start request as JSON, with `edit` applied to its fields.
    fn start_json(edit: impl FnOnce(&mut serde_json::Value)) -> Vec<u8> {
        let mut v = serde_json::to_value(start()).unwrap();
        edit(&mut v);
        serde_json::to_vec(&v).unwrap()
    }

    #[test]
    fn a_launcher_of_the_same_build_is_taken() {
        assert_eq!(refusal(&start()), None);
    }

    #[test]
    fn a_different_layout_version_protocol_or_placement_is_refused_with_a_reason() {
        let s = Start {
            fingerprint: "sparc-be-32bit tick32".into(),
            ..start()
        };
        let why = refusal(&s).expect("refused");
        assert!(why.contains("layout") && why.contains("sparc-be"), "{why}");
        let s = Start {
            version: "0.0.1".into(),
            ..start()
        };
        assert!(refusal(&s).expect("refused").contains("0.0.1"));
        let s = Start {
            protocol: wire::PROTOCOL + 1,
            ..start()
        };
        assert!(refusal(&s).expect("refused").contains("protocol"));
        let s = Start { slot: 1, ..start() };
        assert!(refusal(&s).expect("refused").contains("no agent"));
        let s = Start {
            placement: Placement::local(0),
            ..start()
        };
        assert!(refusal(&s).expect("refused").contains("0 hunters"));
    }

    #[test]
    fn names_that_leave_their_folder_or_widen_a_key_are_refused_before_anything_is_made() {
        for bad in [
            "/tmp/x/", "../../h", "a/b", "..", "r*", "r$x", "", "a b", "r\u{0}",
        ] {
            for field in ["run_id", "host"] {
                let body = start_json(|v| v[field] = bad.into());
                let e = parse_start(Some(&body)).expect_err(bad);
                let kind = if field == "run_id" {
                    "run id"
                } else {
                    "host name"
                };
                assert!(e.contains(kind), "{field}={bad:?}: {e}");
                assert!(!e.contains('\n'), "{e}");
            }
        }
        let e = parse_start(Some(&start_json(|v| v["host"] = "launcher".into()))).unwrap_err();
        assert!(e.contains("launcher"), "{e}");
        // A run id that is fine alone but too long once this host's slot is added.
        let long = "r".repeat(swarmhunt_shared::name::MAX_NAME_LEN);
        let e = parse_start(Some(&start_json(|v| v["run_id"] = long.into()))).unwrap_err();
        assert!(e.contains("run id"), "{e}");
        assert!(parse_start(Some(&start_json(|_| {}))).is_ok());
    }

    #[test]
    fn a_start_that_is_not_one_is_refused_in_one_line() {
        assert!(parse_start(None).unwrap_err().contains("without a body"));
        for body in [
            &b"garbage"[..],
            b"{}",
            b"[1,2]",
            b"{\"protocol\":3}",
            b"\xff\xfe",
            br#"{"protocol":3,"finger\nprint":""}"#,
        ] {
            let e = parse_start(Some(body)).expect_err("refused");
            assert!(e.contains("does not parse") && !e.contains('\n'), "{e}");
        }
        let limit = crate::hosts::MAX_HOST_MESSAGE_BYTES;
        assert!(
            parse_start(Some(&vec![b' '; limit + 1]))
                .unwrap_err()
                .contains("bytes")
        );
        let at_limit = parse_start(Some(&vec![b' '; limit])).unwrap_err();
        assert!(at_limit.contains("does not parse"), "{at_limit}");
        let e = parse_start(Some(&start_json(|v| v["scenario"] = "name = 3".into()))).unwrap_err();
        assert!(e.starts_with("the scenario:") && !e.contains('\n'), "{e}");
        let e = parse_start(Some(&start_json(|v| {
            v["placement"]["hunters"] = serde_json::json!([null, null, 0]);
        })))
        .unwrap_err();
        assert!(e.contains("4 hunters, the placement 3"), "{e}");
    }

    proptest::proptest! {
        #![proptest_config(proptest::prelude::ProptestConfig::with_cases(256))]

        /// Whatever arrives, a start request and an order are decoded or refused in one line,
        /// never a panic.
        #[test]
        fn any_bytes_as_a_start_or_an_order_are_refused_in_one_line(
            bytes in proptest::collection::vec(proptest::prelude::any::<u8>(), 0..512),
        ) {
            if let Err(e) = parse_start(Some(&bytes)) {
                proptest::prop_assert!(!e.contains('\n'), "{}", e);
            }
            let _ = serde_json::from_slice::<Control>(&bytes);
        }

        #[test]
        fn a_valid_start_with_bytes_changed_is_taken_or_refused_in_one_line(
            flips in proptest::collection::vec((0usize..100_000, proptest::prelude::any::<u8>()), 1..8),
        ) {
            let mut body = start_json(|_| {});
            for (at, byte) in flips {
                let n = body.len();
                body[at % n] = byte;
            }
            if let Err(e) = parse_start(Some(&body)) {
                proptest::prop_assert!(!e.contains('\n'), "{}", e);
            }
        }
    }

    #[test]
    fn a_claim_is_refused_while_a_live_run_holds_its_id_and_leaves_that_run_alone() {
        let id: RunId = format!("t{}claim", std::process::id()).parse().unwrap();
        let live = RunIpc::new(&id, 1);
        let held = live.lock().expect("the live run's lock");
        live.create_root().expect("root");
        let scratch = live.create_scratch_dir().expect("scratch");
        std::fs::write(scratch.join("keep"), b"x").unwrap();
        let e = Claim::take(live.clone()).expect_err("refused");
        assert!(format!("{e:#}").contains("in use"), "{e:#}");
        assert!(live.root().exists() && scratch.join("keep").exists());
        drop(held);
        // Its launcher died: the next claim clears it, and dropping that claim leaves nothing.
        let claim = Claim::take(live.clone()).expect("taken");
        assert!(!live.root().exists() && !scratch.exists());
        live.create_scratch_dir().expect("scratch");
        drop(claim);
        assert_eq!(live.leftovers(), (Vec::new(), false));
        assert!(!live.scratch_dir().exists());
    }
}
