//! `swarmhunt host`: the per-host agent. It listens on a Zenoh endpoint and serves one run at a
//! time: it checks that the launcher's build can talk to it, opens the run's iceoryx2 namespace
//! on this machine, starts and supervises the agents placed here (the same binaries the
//! launcher uses: hunters, and the world or the coordinator if placed here), bridges their
//! topics, reports every start and exit and every line they add to events.jsonl, and at the end
//! sends the files its agents wrote back to the launcher and leaves nothing of the run behind.
//!
//! The agents here get their own run id (`<run id>h<slot>`), so hosts that share one machine
//! (network namespaces in the tests) never share a shared-memory namespace: everything between
//! them goes through the bridge.
//!
//! - this file: [`serve`], the loop that takes one start request at a time and turns away the
//!   rest;
//! - `start`: what a start request must be to be taken, and the [`start::Claim`] on the run's
//!   files that cleans up on every way out;
//! - `hosted`: one taken run, from its agents' first start to the files sent back;
//! - `tail`: what goes back to the launcher: events.jsonl line by line, the agents' files at
//!   the end.

mod hosted;
mod start;
mod tail;

use std::sync::mpsc::{SyncSender, TrySendError};
use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};

use anyhow::Context;
use swarmhunt_shared::RunId;
use swarmhunt_shared::process::StopFlag;
use zenoh::Wait;
use zenoh::query::Query;

use super::wire::{self, StartReply};
use super::{ZenohBase, host_config, open_session, z};
pub(crate) use hosted::Allowed;
use hosted::Hosted;
use start::parse_start;

/// What the host is doing, as a start request that arrives meanwhile is told.
#[derive(Debug, Clone)]
enum Busy {
    /// A start request is being checked.
    Starting,
    Serving {
        run: RunId,
        since: Instant,
    },
}

/// Serves runs on `listen` until SIGINT/SIGTERM (or after one run with `once`).
/// `allowed`: the programs the operator lets run as agents placed here (`--agent`).
pub fn serve(
    listen: &str,
    once: bool,
    zenoh: &ZenohBase,
    allowed: &hosted::Allowed,
) -> anyhow::Result<()> {
    let stop = StopFlag::install();
    let session = open_session(host_config(zenoh, listen)?)
        .with_context(|| format!("cannot listen on {listen}"))?;
    let busy: Arc<Mutex<Option<Busy>>> = Arc::new(Mutex::new(None));
    let (queries, requests) = std::sync::mpsc::sync_channel::<Query>(1);
    let _start = z(session
        .declare_queryable(wire::START_KEY)
        .callback({
            let busy = Arc::clone(&busy);
            move |q| take_or_turn_away(q, &busy, &queries)
        })
        .wait())?;
    let _clock = z(session
        .declare_queryable(wire::CLOCK_KEY)
        .callback(|q| {
            let now = swarmhunt_shared::clock::monotonic_ns().to_le_bytes();
            let _ = q.reply(q.key_expr().clone(), now.to_vec()).wait();
        })
        .wait())?;
    tracing::info!("swarmhunt host: listening on {listen}");
    eprintln!("swarmhunt host: listening on {listen}");
    let set_busy = |b: Option<Busy>| *busy.lock().unwrap_or_else(|p| p.into_inner()) = b;
    while !stop.stopped() {
        let Ok(query) = requests.recv_timeout(Duration::from_millis(200)) else {
            continue;
        };
        let body = query.payload().map(|p| p.to_bytes().into_owned());
        let opened = parse_start(body.as_deref()).and_then(|(s, cfg)| {
            Hosted::open(&session, s, &cfg, allowed).map_err(|e| format!("{e:#}"))
        });
        // The host's state first, then the answer: a launcher that asks again at once must
        // find the host as the answer left it.
        match opened {
            Ok(hosted) => {
                let id = hosted.run_id().clone();
                set_busy(Some(Busy::Serving {
                    run: id.clone(),
                    since: Instant::now(),
                }));
                answer(query, &StartReply::Ready);
                eprintln!("swarmhunt host: run {id} started");
                if let Err(e) = hosted.serve(&stop) {
                    eprintln!("swarmhunt host: run {id}: {e:#}");
                }
                eprintln!("swarmhunt host: run {id} finished");
                set_busy(None);
                if once {
                    break;
                }
            }
            Err(reason) => {
                set_busy(None);
                answer(query, &refused(&reason));
                eprintln!("swarmhunt host: refused a run: {reason}");
            }
        }
    }
    let _ = z(session.close().wait());
    Ok(())
}

/// Takes a start request if the host is idle (the serve loop then has it, and the host is
/// busy until the loop says otherwise); answers any other at once that the host is busy, and
/// with what: a host serves one run at a time.
fn take_or_turn_away(q: Query, busy: &Mutex<Option<Busy>>, queries: &SyncSender<Query>) {
    let mut state = busy.lock().unwrap_or_else(|p| p.into_inner());
    let reason = match &*state {
        Some(Busy::Starting) => "busy: it is checking another start request".to_string(),
        Some(Busy::Serving { run, since }) => format!(
            "busy: it is serving run {run} (for {:.0} s)",
            since.elapsed().as_secs_f64()
        ),
        // Idle, the channel is empty: a send fails only once the loop has stopped.
        None => match queries.try_send(q) {
            Ok(()) => {
                *state = Some(Busy::Starting);
                return;
            }
            Err(TrySendError::Full(q) | TrySendError::Disconnected(q)) => {
                drop(state);
                answer(q, &refused("the host is stopping"));
                return;
            }
        },
    };
    drop(state);
    answer(q, &refused(&reason));
}

fn refused(reason: &str) -> StartReply {
    StartReply::Refused {
        reason: reason.to_string(),
    }
}

/// Answers a start request; the query ends when it is dropped, and only then does the
/// launcher's request complete.
fn answer(query: Query, reply: &StartReply) {
    let body = serde_json::to_vec(reply).unwrap_or_default();
    if let Err(e) = query.reply(query.key_expr().clone(), body).wait() {
        tracing::warn!("cannot answer a start request: {e}");
    }
}
