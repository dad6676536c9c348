//! Fault plans: what `--kill` adds to a scenario's `[[faults]]`, so every process of the run
//! knows the plan (the world holds the tick of a planned kill until it is done). The added
//! faults are rounded to ticks as the scenario's own were when it was loaded.

/// Adds the faults of one `--kill` to the scenario, so every process knows the plan.
pub fn add_kills(
    cfg: &mut swarmhunt_shared::Scenario,
    spec: &str,
    respawn_after_s: Option<f64>,
) -> Result<(), String> {
    use rand::RngExt;
    use swarmhunt_shared::scenario::{FaultSpec, round_fault};
    let bad = |why: String| format!("--kill {spec}: {why}");
    let n = cfg.hunters.len();
    if let Some(k) = spec.strip_prefix("random:") {
        let k: usize = k
            .parse()
            .map_err(|_| bad("K must be a whole number".into()))?;
        if k > n && respawn_after_s.is_none() {
            return Err(bad(format!(
                "{k} kills of {n} hunters: without --respawn-after each hunter dies once at most"
            )));
        }
        // Seeded by the scenario: the same run kills the same hunters at the same times.
        let mut rng =
            swarmhunt_shared::seeding::stream(cfg.seed, swarmhunt_shared::seeding::Stream::Faults);
        for _ in 0..k {
            let hunter = rng.random_range(0..n);
            let mut fault = FaultSpec {
                agent: swarmhunt_shared::AgentId::Hunter(hunter).to_string(),
                at_s: rng.random_range(0.15..0.6) * cfg.duration_s,
                respawn_after_s,
            };
            round_fault(&mut fault, cfg.control_dt_s);
            cfg.faults.push(fault);
        }
        return Ok(());
    }
    let (agent, at) = spec
        .split_once('@')
        .ok_or_else(|| bad("expected AGENT@SECONDS or random:K".into()))?;
    let Some(id) = swarmhunt_shared::AgentId::in_swarm(agent, n) else {
        return Err(bad(format!(
            "no agent '{agent}' (world, coordinator, hunter-0..hunter-{})",
            n.saturating_sub(1)
        )));
    };
    let at: f64 = at
        .parse()
        .map_err(|_| bad(format!("'{at}' is not a number of seconds")))?;
    if !(at.is_finite() && at > 0.0 && at < cfg.duration_s) {
        return Err(bad(format!(
            "the time must be after 0 and before the end ({} s)",
            cfg.duration_s
        )));
    }
    let respawn = if id.is_hunter() {
        respawn_after_s
    } else {
        None
    };
    let mut fault = FaultSpec {
        agent: id.to_string(),
        at_s: at,
        respawn_after_s: respawn,
    };
    round_fault(&mut fault, cfg.control_dt_s);
    if fault.at_s <= 0.0 {
        return Err(bad(format!(
            "{at} s is before the first control period ends; kills happen on ticks of {} s",
            cfg.control_dt_s
        )));
    }
    cfg.faults.push(fault);
    Ok(())
}
