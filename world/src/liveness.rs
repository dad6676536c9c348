//! Which agents are there, as the world process sees it: the start barrier, waiting out the
//! scenario's planned kills, hellos from restarted agents, and the node-state sweeps that find the dead.
//!
//! A lost hunter's drone goes to the failsafe and the world stops waiting for it; a lost
//! coordinator means ticks go on without assignments until it is back.

use std::time::{Duration, Instant};

use anyhow::bail;
use swarmhunt_shared::AgentId;
use swarmhunt_shared::ipc::WorldEndpoint;
use swarmhunt_shared::messages::{Hello, Role};
use swarmhunt_shared::process::StopFlag;
use swarmhunt_shared::runfolder::{Recorder, RunEvent};

use crate::task::WorldTask;

/// The process each agent's hellos came from (its pid), and how many of the agent's losses the
/// world had recorded at that hello. A hello from another process means the one before it is
/// gone, whether or not a sweep caught it: in real time a coordinator (or a hunter) restarted
/// within a period is never seen dead in its node state, its successor says hello first. The
/// loss count tells whether that death is news: a sweep may have caught it already and the
/// successor's first message (read before its hello) marked the agent found again.
#[derive(Debug, Default)]
pub(crate) struct Processes {
    hunters: Vec<Option<HelloFrom>>,
    coordinator: Option<HelloFrom>,
}

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
struct HelloFrom {
    pid: u32,
    losses: u32,
}

impl Processes {
    pub fn new(hunters: usize) -> Self {
        Self {
            hunters: vec![None; hunters],
            coordinator: None,
        }
    }

    /// Notes the process behind `h` (`losses`: the agent's losses recorded so far); returns
    /// the agent if its earlier process is gone and its death was not recorded since that
    /// process said hello.
    /// The process hunter `i`'s hellos came from last.
    fn hunter_pid(&self, i: usize) -> Option<u32> {
        self.hunters.get(i).copied().flatten().map(|b| b.pid)
    }

    fn note(&mut self, h: &Hello, losses: impl Fn(AgentId) -> u32) -> Option<AgentId> {
        let (slot, agent) = match h.role() {
            Some(Role::Hunter) => (
                self.hunters.get_mut(h.id as usize)?,
                AgentId::Hunter(h.id as usize),
            ),
            Some(Role::Coordinator) => (&mut self.coordinator, AgentId::Coordinator),
            _ => return None,
        };
        let now = losses(agent);
        let before = slot.replace(HelloFrom {
            pid: h.pid,
            losses: now,
        });
        before
            .is_some_and(|b| b.pid != h.pid && b.losses == now)
            .then_some(agent)
    }
}

/// Hellos from restarted agents: hand them the tick in progress and expect them again.
pub(crate) fn welcome_back(
    ep: &mut WorldEndpoint,
    task: &mut WorldTask,
    procs: &mut Processes,
    rec: &mut Recorder,
) -> anyhow::Result<()> {
    let mut hellos = Vec::new();
    ep.receive_hellos(&mut hellos)?;
    for h in hellos {
        greet(ep, task, procs, rec, &h)?;
    }
    Ok(())
}

fn greet(
    ep: &mut WorldEndpoint,
    task: &mut WorldTask,
    procs: &mut Processes,
    rec: &mut Recorder,
    h: &Hello,
) -> anyhow::Result<()> {
    if h.role() == Some(Role::Hunter)
        && let Some(before) = procs.hunter_pid(h.id as usize)
        && before != h.pid
    {
        task.process_replaced(h.id as usize, before);
    }
    if let Some(replaced) = procs.note(h, |a| task.losses(a)) {
        // Its predecessor died unseen: lost now (a no-op if it was known lost already).
        lose(task, replaced, "hello of a new process", rec)?;
        // This process's hello counts from after that loss.
        let _ = procs.note(h, |a| task.losses(a));
    }
    match h.role() {
        Some(Role::Hunter) if task.is_lost(h.id as usize) => {
            ep.reconnect(Some(h.id as usize))?;
            task.mark_found(h.id as usize);
        }
        Some(Role::Coordinator) if task.coordinator_lost() => ep.reconnect(None)?,
        _ => {}
    }
    Ok(())
}

/// Holds the current tick until `agent` (restarted) says hello, at most `limit` or until the
/// run is stopped (Ctrl-C is not held up); returns whether it did.
pub(crate) fn await_hello(
    ep: &mut WorldEndpoint,
    task: &mut WorldTask,
    procs: &mut Processes,
    rec: &mut Recorder,
    agent: AgentId,
    (limit, stop): (Duration, &StopFlag),
) -> anyhow::Result<bool> {
    let want = |h: &Hello| match (agent, h.role()) {
        (AgentId::Coordinator, role) => role == Some(Role::Coordinator),
        (AgentId::Hunter(i), role) => role == Some(Role::Hunter) && h.id as usize == i,
        (AgentId::World, _) => false,
    };
    let start = Instant::now();
    let mut hellos = Vec::new();
    while start.elapsed() < limit && !stop.stopped() {
        hellos.clear();
        ep.receive_hellos(&mut hellos)?;
        let mut found = false;
        for h in &hellos {
            greet(ep, task, procs, rec, h)?;
            found |= want(h);
        }
        if found {
            return Ok(true);
        }
        ep.wait_inbox(Duration::from_millis(5))?;
    }
    Ok(false)
}

/// Waits until `agent`'s node is no longer alive (at most `limit`, or until the run is stopped).
pub(crate) fn await_death(
    agent: AgentId,
    ep: &WorldEndpoint,
    (limit, stop): (Duration, &StopFlag),
) -> anyhow::Result<()> {
    let name = agent.to_string();
    let start = Instant::now();
    while start.elapsed() < limit && !stop.stopped() {
        if !ep.nodes()?.is_alive(&name) {
            return Ok(());
        }
        ep.wait_inbox(Duration::from_millis(2))?;
    }
    Ok(())
}

/// Marks `agent` as gone in the world and logs it.
pub(crate) fn lose(
    task: &mut WorldTask,
    agent: AgentId,
    how: &str,
    rec: &mut Recorder,
) -> anyhow::Result<()> {
    let newly_lost = match agent {
        AgentId::Coordinator => !task.coordinator_lost(),
        AgentId::Hunter(i) => !task.is_lost(i),
        AgentId::World => false,
    };
    if !newly_lost {
        return Ok(());
    }
    match agent {
        AgentId::Hunter(i) => task.mark_lost(i),
        _ => task.mark_coordinator_lost(),
    }
    let t = task.world().time_s();
    let lost = RunEvent::Lost {
        agent: agent.to_string(),
        via: how.to_string(),
    };
    rec.event(lost.at(t))?;
    Ok(())
}

/// Looks at the node states of `hunters` (and the coordinator's if `coordinator`); the dead
/// are marked lost.
pub(crate) fn sweep(
    ep: &WorldEndpoint,
    task: &mut WorldTask,
    rec: &mut Recorder,
    hunters: Vec<usize>,
    coordinator: bool,
) -> anyhow::Result<()> {
    let nodes = ep.nodes()?;
    for i in hunters {
        if !nodes.is_alive(&AgentId::Hunter(i).to_string()) {
            lose(task, AgentId::Hunter(i), "node state", rec)?;
        }
    }
    if coordinator && !nodes.is_alive("coordinator") {
        lose(task, AgentId::Coordinator, "node state", rec)?;
    }
    Ok(())
}

/// The start barrier: every hunter and the coordinator have their ports open.
pub(crate) fn wait_for_hellos(
    ep: &mut WorldEndpoint,
    procs: &mut Processes,
    hunters: usize,
    timeout: Duration,
    stop: &StopFlag,
) -> anyhow::Result<()> {
    let mut seen_hunters = vec![false; hunters];
    let mut seen_coordinator = false;
    let mut hellos: Vec<Hello> = Vec::new();
    let start = Instant::now();
    loop {
        hellos.clear();
        ep.receive_hellos(&mut hellos)?;
        for h in &hellos {
            // No one is lost before the start: a second process of an agent is not a death.
            let _ = procs.note(h, |_| 0);
            match h.role() {
                Some(Role::Hunter) if (h.id as usize) < hunters => {
                    seen_hunters[h.id as usize] = true;
                }
                Some(Role::Coordinator) => seen_coordinator = true,
                _ => {}
            }
        }
        if seen_coordinator && seen_hunters.iter().all(|s| *s) {
            return Ok(());
        }
        if start.elapsed() > timeout || stop.stopped() {
            let mut missing: Vec<String> = (0..hunters)
                .filter(|&i| !seen_hunters[i])
                .map(|i| AgentId::Hunter(i).to_string())
                .collect();
            if !seen_coordinator {
                missing.push("coordinator".into());
            }
            bail!("agents never came up: {}", missing.join(", "));
        }
        ep.wait_inbox(Duration::from_millis(20))?;
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn hello(role: Role, id: u32, pid: u32) -> Hello {
        Hello {
            pid,
            ..Hello::new(role, id)
        }
    }

    #[test]
    fn a_new_process_reports_its_predecessor_only_if_that_death_is_news() {
        let mut procs = Processes::new(2);
        let mut losses = 0;
        let c = |pid| hello(Role::Coordinator, 0, pid);
        assert_eq!(procs.note(&c(10), |_| losses), None);
        assert_eq!(
            procs.note(&c(10), |_| losses),
            None,
            "the same process again"
        );
        // A sweep recorded process 10's death; its successor's message came before its hello.
        losses += 1;
        assert_eq!(procs.note(&c(11), |_| losses), None, "already recorded");
        // Process 11 dies unseen: its successor's hello is the news.
        assert_eq!(procs.note(&c(12), |_| losses), Some(AgentId::Coordinator));
        losses += 1;
        assert_eq!(
            procs.note(&c(12), |_| losses),
            None,
            "settled after the loss"
        );
        assert_eq!(
            procs.note(&c(13), |_| losses),
            Some(AgentId::Coordinator),
            "a loss recorded for 12's predecessor is not 12's"
        );
    }

    #[test]
    fn hunters_are_counted_apart_and_strangers_ignored() {
        let mut procs = Processes::new(2);
        let h = |id, pid| hello(Role::Hunter, id, pid);
        assert_eq!(procs.note(&h(0, 20), |_| 0), None);
        assert_eq!(procs.note(&h(1, 21), |_| 0), None);
        assert_eq!(
            procs.note(&h(1, 22), |a| u32::from(a == AgentId::Hunter(0))),
            Some(AgentId::Hunter(1)),
            "hunter 0's loss is not hunter 1's"
        );
        assert_eq!(procs.note(&h(7, 23), |_| 0), None, "no such hunter");
    }
}
