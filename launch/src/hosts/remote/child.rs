//! An agent's process on another host, as the supervisor sees it: it is started, signalled
//! and reaped through the host's orders and reports.

use std::os::unix::process::ExitStatusExt;
use std::process::ExitStatus;
use std::sync::Arc;

use swarmhunt_shared::AgentId;

use super::connect::HostEnd;
use crate::agent_process::RemoteProcess;
use crate::hosts::wire::Control;

/// The wait status of a process killed by SIGKILL.
const SIGKILLED: i32 = 9;

/// An agent's process on another host, as the supervisor sees it.
pub(crate) struct RemoteChild {
    pub(super) host: Arc<HostEnd>,
    pub(super) agent: AgentId,
    pub(super) pid: u32,
}

impl std::fmt::Debug for RemoteChild {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(
            f,
            "{} (pid {}) on {}",
            self.agent, self.pid, self.host.spec.name
        )
    }
}

impl RemoteChild {
    /// How it ended, if its host has said so. Once the host has finished the run, a process
    /// it did not report has been killed with the rest.
    fn status(&self) -> Option<ExitStatus> {
        let r = self.host.reports();
        match r.exited.get(&self.pid) {
            Some(&ws) => Some(ExitStatus::from_raw(ws)),
            None if r.over() => Some(ExitStatus::from_raw(SIGKILLED)),
            None => None,
        }
    }
}

impl RemoteProcess for RemoteChild {
    fn id(&self) -> u32 {
        self.pid
    }

    fn try_wait(&mut self) -> Option<ExitStatus> {
        self.status()
    }

    /// SIGKILL on its host, and wait for the host's report (a host that does not answer counts
    /// as the kill done).
    fn kill_and_wait(&mut self) -> ExitStatus {
        if let Some(s) = self.status() {
            return s;
        }
        let _ = self.host.order(Control::Kill { agent: self.agent });
        let pid = self.pid;
        self.host
            .await_report(|r| {
                let gone = r.over().then_some(SIGKILLED);
                r.exited.get(&pid).copied().or(gone)
            })
            .map_or(ExitStatus::from_raw(SIGKILLED), ExitStatus::from_raw)
    }

    /// SIGTERM on its host.
    fn terminate(&self) {
        let _ = self.host.order(Control::Terminate { agent: self.agent });
    }
}
