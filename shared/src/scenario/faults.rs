//! The fault plan in ticks: a kill happens at a tick, and the world (which holds that tick
//! until it is done) and the launcher (which does it) read the same plan, so they agree on
//! which tick without comparing float times.

use super::{FaultSpec, Scenario};
use crate::AgentId;

/// Rounds fault times to whole control periods: a kill happens at a tick, and the world and the
/// launcher must agree on which one (also for the respawn). Scenario loading does it for the
/// `[[faults]]` of the file; faults added later go through [`round_fault`].
pub(crate) fn round_faults(s: &mut Scenario) {
    let dt = s.control_dt_s;
    for f in &mut s.faults {
        round_fault(f, dt);
    }
}

/// Rounds one fault's times to whole control periods of `dt` (a respawn takes at least one).
pub fn round_fault(f: &mut FaultSpec, dt: f64) {
    if !(dt.is_finite() && dt > 0.0) {
        return;
    }
    let to_tick = |t: f64| (t / dt).round() * dt;
    f.at_s = to_tick(f.at_s);
    // Only valid (positive) delays are rounded; validation judges the others as written.
    f.respawn_after_s = f
        .respawn_after_s
        .map(|r| if r > 0.0 { to_tick(r).max(dt) } else { r });
}

/// Gives every hunter's fault of `s` that has no respawn delay of its own the run's default
/// (`--respawn-after`), rounded to ticks: the one fault plan that every process reads, and the
/// resolved scenario.toml, then hold it (the world holds the respawn's tick; a default known
/// only to the launcher would land on wall time).
pub fn default_respawns(s: &mut Scenario, respawn_after_s: f64) {
    let (n, dt) = (s.hunters.len(), s.control_dt_s);
    for f in &mut s.faults {
        let hunter = AgentId::in_swarm(&f.agent, n).is_some_and(|a| a.is_hunter());
        if hunter && f.respawn_after_s.is_none() {
            f.respawn_after_s = Some(respawn_after_s);
            round_fault(f, dt);
        }
    }
}

/// The whole number of control periods of `dt` nearest to `s` seconds.
pub fn to_ticks(s: f64, dt: f64) -> u64 {
    (s / dt).round() as u64
}

/// One planned kill.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct PlannedKill {
    pub agent: AgentId,
    pub at_tick: u64,
    /// When the killed agent is started again (hunters only).
    pub respawn_tick: Option<u64>,
}

/// The scenario's kills and respawns in tick order; each is handed out once.
#[derive(Debug, Clone, Default)]
pub struct FaultPlan {
    kills: Vec<PlannedKill>,
    respawns: Vec<(u64, AgentId)>,
}

impl FaultPlan {
    /// The plan of `cfg`'s faults (their times are whole ticks after loading; a run's default
    /// respawn delay is in them, see [`default_respawns`]).
    pub fn new(cfg: &Scenario) -> Self {
        let dt = cfg.control_dt_s;
        let n = cfg.hunters.len();
        let mut kills: Vec<PlannedKill> = cfg
            .faults
            .iter()
            .filter_map(|f| {
                let agent = AgentId::in_swarm(&f.agent, n)?;
                let at_tick = to_ticks(f.at_s, dt);
                let respawn_tick = f
                    .respawn_after_s
                    .filter(|_| agent.is_hunter())
                    .map(|r| at_tick + to_ticks(r, dt));
                Some(PlannedKill {
                    agent,
                    at_tick,
                    respawn_tick,
                })
            })
            .collect();
        kills.sort_by_key(|k| k.at_tick);
        let mut respawns: Vec<(u64, AgentId)> = kills
            .iter()
            .filter_map(|k| Some((k.respawn_tick?, k.agent)))
            .collect();
        respawns.sort_by_key(|r| r.0);
        Self { kills, respawns }
    }

    /// Is a kill or a respawn due at `tick` that was not handed out yet?
    pub fn any_due(&self, tick: u64) -> bool {
        self.kills.first().is_some_and(|k| k.at_tick <= tick)
            || self.respawns.first().is_some_and(|r| r.0 <= tick)
    }

    /// The kills due at `tick` that were not handed out yet.
    pub fn due(&mut self, tick: u64) -> Vec<PlannedKill> {
        let n = self.kills.iter().take_while(|k| k.at_tick <= tick).count();
        self.kills.drain(..n).collect()
    }

    /// The hunters due back at `tick` that were not handed out yet.
    pub fn respawns_due(&mut self, tick: u64) -> Vec<AgentId> {
        let n = self.respawns.iter().take_while(|r| r.0 <= tick).count();
        self.respawns.drain(..n).map(|(_, a)| a).collect()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn fault(agent: &str, at_s: f64, respawn_after_s: Option<f64>) -> FaultSpec {
        FaultSpec {
            agent: agent.into(),
            at_s,
            respawn_after_s,
        }
    }

    #[test]
    fn kills_and_respawns_come_due_once_at_their_tick() {
        let mut cfg = crate::scenario::load("scenario1").unwrap();
        cfg.control_dt_s = 0.1;
        cfg.faults = vec![
            fault("hunter-1", 3.0, Some(0.5)),
            fault("coordinator", 1.0, Some(9.0)),
            fault("hunter-0", 1.0, None),
        ];
        let mut plan = FaultPlan::new(&cfg);
        assert!(plan.due(9).is_empty());
        let at_10: Vec<AgentId> = plan.due(10).iter().map(|k| k.agent).collect();
        assert_eq!(at_10, [AgentId::Coordinator, AgentId::Hunter(0)]);
        assert!(plan.due(10).is_empty());
        let k = plan.due(31);
        assert_eq!(k[0].respawn_tick, Some(35));
        assert!(plan.respawns_due(34).is_empty());
        assert_eq!(plan.respawns_due(40), [AgentId::Hunter(1)]);
        assert!(plan.respawns_due(40).is_empty());
    }

    #[test]
    fn a_default_respawn_applies_to_hunters_without_their_own() {
        let mut cfg = crate::scenario::load("scenario1").unwrap();
        cfg.control_dt_s = 0.1;
        cfg.faults = vec![
            fault("hunter-0", 1.0, None),
            fault("coordinator", 2.0, None),
            fault("hunter-1", 3.0, Some(1.0)),
        ];
        default_respawns(&mut cfg, 0.32);
        // Into the scenario itself, rounded to ticks: the world and the launcher read one plan.
        assert_eq!(cfg.faults[0].respawn_after_s, Some(0.30000000000000004));
        assert_eq!(
            cfg.faults[1].respawn_after_s, None,
            "the coordinator is not respawned"
        );
        assert_eq!(
            cfg.faults[2].respawn_after_s,
            Some(1.0),
            "its own delay wins"
        );
        let mut plan = FaultPlan::new(&cfg);
        let kills = plan.due(100);
        assert_eq!(kills[0].respawn_tick, Some(13));
        assert_eq!(kills[1].respawn_tick, None);
        assert_eq!(kills[2].respawn_tick, Some(40));
    }

    /// A kill of the dead keeps its respawn: every process reads the same plan, whatever it
    /// saw of the agent before (the respawn of an agent that is back already does nothing).
    #[test]
    fn a_kill_of_the_dead_keeps_its_respawn() {
        let mut cfg = crate::scenario::load("scenario1").unwrap();
        cfg.control_dt_s = 0.1;
        cfg.faults = vec![
            fault("hunter-1", 1.0, Some(2.0)),
            fault("hunter-1", 2.0, Some(2.0)),
        ];
        let mut plan = FaultPlan::new(&cfg);
        assert_eq!(plan.due(10).len(), 1);
        assert_eq!(plan.due(20).len(), 1);
        assert_eq!(plan.respawns_due(30), [AgentId::Hunter(1)]);
        assert_eq!(plan.respawns_due(40), [AgentId::Hunter(1)]);
    }

    #[test]
    fn rounding_puts_times_on_ticks() {
        let mut f = fault("hunter-0", 1.04, Some(0.01));
        round_fault(&mut f, 0.1);
        assert!((f.at_s - 1.0).abs() < 1e-12);
        assert_eq!(f.respawn_after_s, Some(0.1));
    }
}
