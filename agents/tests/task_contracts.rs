//! The hunter and coordinator nodes with scripted inputs over the in-process bus: what each
//! node does with early, late, forged and misaddressed messages (SPEC §3). The same node code
//! runs over iceoryx2, so these are the transport-independent contracts (the model is dora's
//! `examples/rust-dataflow/node/src/tests.rs`).

use swarmhunt_agents::coordinator::CoordinatorTask;
use swarmhunt_agents::hunter::{HunterTask, Lost, Rejected};
use swarmhunt_agents::links::Link;
use swarmhunt_agents::timing::NoTimer;
use swarmhunt_shared::Scenario;
use swarmhunt_shared::messages::{Assignment, HunterState, Observation, TargetMsg, TickMsg};
use swarmhunt_shared::scenario;
use swarmhunt_shared::transport::{
    CoordinatorPort, HunterPort, InProcBus, TransportError, WorldPort,
};

/// Four hunters around a hovering target, no obstacles.
fn four_hunters() -> Scenario {
    scenario::parse(
        "name = \"contracts\"\n\
         [[hunters]]\nstart = [3.0, 0.0, 3.0]\n[[hunters]]\nstart = [-3.0, 0.0, 3.0]\n\
         [[hunters]]\nstart = [0.0, 3.0, 3.0]\n[[hunters]]\nstart = [0.0, -3.0, 3.0]\n\
         [target]\nstart = [0.0, 0.0, 3.0]\n",
        "contracts.toml",
    )
    .expect("valid")
}

/// Hunter 0's own sensing of tick `k`: flying in towards the target, which it sees.
fn observation(k: u64) -> Observation {
    Observation {
        tick: k,
        hunter_id: 0,
        position: [1.6 - 0.02 * k as f64, 0.1, 3.0],
        velocity: [-0.2, 0.0, 0.05],
        target_visible: 1,
        target_position: [0.0, 0.0, 3.0],
        ..Observation::default()
    }
}

/// Hunter `i`'s V2V state after tick `k`: hunter 1 close beside hunter 0, inside its
/// avoidance cylinder, so the neighbour states change what hunter 0 decides.
fn neighbour(i: u32, k: u64) -> HunterState {
    let base = [
        [0.0; 3],
        [1.4, 1.0, 3.2],
        [-2.0, 0.0, 3.0],
        [0.0, -2.0, 3.0],
    ][i as usize];
    HunterState {
        id: i,
        tick: k,
        heartbeat: k + 1,
        position: [base[0] + 0.03 * k as f64, base[1], base[2]],
        velocity: [0.3, 0.0, 0.0],
        next_waypoint: base,
        ..HunterState::default()
    }
}

/// The coordinator's assignment after tick `k`: all four live, gate open, 2 m vertices.
fn assignment(k: u64) -> Assignment {
    let mut a = Assignment {
        tick: k,
        epoch: 1,
        n_hunters: 4,
        target_valid: 1,
        valid: 1,
        go: 1,
        target_position: [0.0, 0.0, 3.0],
        ..Assignment::default()
    };
    a.live[..4].fill(1);
    a.offsets[..4].copy_from_slice(&[
        [2.0, 0.0, 0.0],
        [-2.0, 0.0, 0.0],
        [0.0, 2.0, 0.0],
        [0.0, -2.0, 0.0],
    ]);
    a
}

fn tick(k: u64) -> TickMsg {
    TickMsg {
        tick: k,
        sim_time_s: k as f64 * 0.1,
        ..TickMsg::default()
    }
}

/// When a message of tick j reaches hunter 0: before its decision of j+1 (on time), or
/// already before its decision of j (early: the sender is a tick ahead).
#[derive(Debug, Clone, Copy, PartialEq)]
enum Arrival {
    OnTime,
    Early,
    Never,
}

/// What a scripted run of hunter 0 decided, as bits, and what it rejected and lost.
#[derive(Debug, PartialEq)]
struct Run {
    decisions: Vec<Vec<u64>>,
    rejected: Rejected,
    lost: Lost,
}

/// Hunter 0 computes ticks 0..`ticks` over the bus; neighbour states and assignments of
/// tick j arrive as `states` and `assignments` say; `inject(k, bus)` adds messages just
/// before decision k.
fn run_hunter(
    ticks: u64,
    states: Arrival,
    assignments: Arrival,
    inject: impl FnMut(u64, &mut InProcBus),
) -> Run {
    run_hunter_in(
        &four_hunters(),
        ticks,
        states,
        assignments,
        |_, _| true,
        inject,
    )
}

/// [`run_hunter`] in `cfg`, where only the neighbour states `(sender, tick)` that `sent` lets
/// through are published.
fn run_hunter_in(
    cfg: &Scenario,
    ticks: u64,
    states: Arrival,
    assignments: Arrival,
    sent: impl Fn(u32, u64) -> bool,
    mut inject: impl FnMut(u64, &mut InProcBus),
) -> Run {
    let mut bus = InProcBus::new(4);
    let mut task = HunterTask::new(cfg, 0);
    let mut decisions = Vec::new();
    let due = |arrival: Arrival, k: u64| match arrival {
        Arrival::OnTime => k.checked_sub(1),
        Arrival::Early => Some(k),
        Arrival::Never => None,
    };
    for k in 0..ticks {
        if let Some(j) = due(states, k) {
            for i in (1..4).filter(|&i| sent(i, j)) {
                bus.hunter(i as usize)
                    .publish_state(&neighbour(i, j))
                    .expect("bus");
            }
        }
        if let Some(j) = due(assignments, k) {
            bus.coordinator()
                .publish_assignment(&assignment(j))
                .expect("bus");
        }
        inject(k, &mut bus);
        bus.world()
            .publish_observation(&observation(k))
            .expect("bus");
        let d = task
            .on_tick(&tick(k), &mut bus.hunter(0), &mut NoTimer)
            .expect("bus")
            .expect("an observation of this tick");
        let c = &d.command;
        let mut bits: Vec<u64> = [c.roll, c.pitch, c.yaw, c.thrust_n]
            .iter()
            .map(|x| x.to_bits())
            .collect();
        bits.extend(d.state.next_waypoint.map(f64::to_bits));
        bits.extend([c.tick, d.state.epoch.into(), u64::from(d.holding)]);
        decisions.push(bits);
    }
    Run {
        decisions,
        rejected: task.rejected,
        lost: task.lost,
    }
}

/// Equal decisions, bit for bit, and equal rejections; else the first tick that differs.
fn assert_same(a: &Run, b: &Run) {
    if let Some(k) = (0..a.decisions.len()).find(|&k| a.decisions.get(k) != b.decisions.get(k)) {
        panic!(
            "the decisions part at tick {k}: {:?} vs {:?}",
            a.decisions[k],
            b.decisions.get(k)
        );
    }
    assert_eq!(a.decisions.len(), b.decisions.len());
    assert_eq!(a.rejected, b.rejected);
}

/// SPEC §3: a hunter decides tick k from its neighbours' states of k−1. A neighbour that is
/// already a tick ahead must not change what it decides (same command bits), or the result
/// would depend on process timing.
#[test]
fn a_neighbour_state_of_tick_k_before_the_decision_of_k_changes_nothing() {
    let on_time = run_hunter(12, Arrival::OnTime, Arrival::OnTime, |_, _| {});
    let early = run_hunter(12, Arrival::Early, Arrival::OnTime, |_, _| {});
    assert_same(&early, &on_time);
    assert_eq!(early.rejected, Rejected::default(), "early is not wrong");
    // The states are used: without them hunter 0 decides otherwise.
    let alone = run_hunter(12, Arrival::Never, Arrival::OnTime, |_, _| {});
    assert_ne!(
        alone.decisions, on_time.decisions,
        "neighbours made no difference"
    );
}

/// Likewise the coordinator's assignment: the one of tick k arriving before hunter 0 decides
/// k is kept for k+1, not used for k.
#[test]
fn an_assignment_of_tick_k_before_the_decision_of_k_changes_nothing() {
    let on_time = run_hunter(12, Arrival::OnTime, Arrival::OnTime, |_, _| {});
    let early = run_hunter(12, Arrival::OnTime, Arrival::Early, |_, _| {});
    assert_same(&early, &on_time);
    let none = run_hunter(12, Arrival::OnTime, Arrival::Never, |_, _| {});
    assert_ne!(
        none.decisions, on_time.decisions,
        "assignments made no difference"
    );
}

/// An assignment beyond the acceptance window (tick > current + 1: no coordinator can have
/// decided it yet) is forged or corrupt: counted as rejected and ignored, and it does not
/// block the genuine assignments that follow it.
#[test]
fn an_assignment_from_the_future_is_counted_and_ignored() {
    let clean = run_hunter(12, Arrival::OnTime, Arrival::OnTime, |_, _| {});
    let forged = run_hunter(12, Arrival::OnTime, Arrival::OnTime, |k, bus| {
        let future = match k {
            3 => k + 2,
            6 => k + 1000,
            _ => return,
        };
        let mut a = assignment(future);
        a.offsets[0] = [0.0, 0.0, 2.0]; // would move hunter 0 if it were used
        bus.coordinator().publish_assignment(&a).expect("bus");
    });
    assert_eq!(
        forged.rejected,
        Rejected {
            assignments: 2,
            ..Rejected::default()
        }
    );
    let ignored = Run {
        rejected: clean.rejected,
        ..forged
    };
    assert_same(&ignored, &clean);
}

/// An observation of another tick, or addressed to another hunter, is rejected and counted;
/// the hunter computes nothing, publishes nothing, and its filters are untouched.
#[test]
fn an_observation_for_the_wrong_tick_or_hunter_is_rejected() {
    let cfg = four_hunters();
    let mut bus = InProcBus::new(4);
    let mut task = HunterTask::new(&cfg, 0);
    let mut fresh = HunterTask::new(&cfg, 0);
    let bad = [
        Observation {
            tick: 3,
            ..observation(2)
        },
        Observation {
            hunter_id: 2,
            ..observation(2)
        },
    ];
    for obs in bad {
        bus.world().publish_observation(&obs).expect("bus");
        // An observation for hunter 2 sits in hunter 2's slot; hand it to hunter 0 as a
        // misrouting transport would.
        let mut port = Misrouted(&mut bus, obs);
        let d = task
            .on_tick(&tick(2), &mut port, &mut NoTimer)
            .expect("bus");
        assert!(d.is_none(), "computed from {obs:?}");
    }
    assert_eq!(task.rejected.observations, 2);
    let mut out = Vec::new();
    bus.world().receive_commands(&mut out).expect("bus");
    assert!(out.is_empty(), "published {out:?}");
    // Tick 3 then comes out exactly as from a hunter that never saw the bad ones.
    let decide = |n: &mut HunterTask, bus: &mut InProcBus| {
        bus.world()
            .publish_observation(&observation(3))
            .expect("bus");
        n.on_tick(&tick(3), &mut bus.hunter(0), &mut NoTimer)
            .expect("bus")
            .expect("decides")
            .command
    };
    let a = decide(&mut task, &mut bus);
    let b = decide(&mut fresh, &mut InProcBus::new(4));
    assert_eq!(
        [a.roll, a.pitch, a.thrust_n].map(f64::to_bits),
        [b.roll, b.pitch, b.thrust_n].map(f64::to_bits)
    );
}

/// Hunter 0's ports, except that the observation is `.1` whatever its address.
struct Misrouted<'a>(&'a mut InProcBus, Observation);

impl HunterPort for Misrouted<'_> {
    fn receive_observation(&mut self) -> Result<Option<Observation>, TransportError> {
        let _ = self
            .0
            .hunter(self.1.hunter_id as usize)
            .receive_observation();
        Ok(Some(self.1))
    }
    fn receive_states(&mut self, out: &mut Vec<HunterState>) -> Result<(), TransportError> {
        self.0.hunter(0).receive_states(out)
    }
    fn receive_assignments(&mut self, out: &mut Vec<Assignment>) -> Result<(), TransportError> {
        self.0.hunter(0).receive_assignments(out)
    }
    fn publish_state(&mut self, m: &HunterState) -> Result<(), TransportError> {
        self.0.hunter(0).publish_state(m)
    }
    fn publish_command(
        &mut self,
        m: &swarmhunt_shared::messages::Command,
    ) -> Result<(), TransportError> {
        self.0.hunter(0).publish_command(m)
    }
}

/// The coordinator decides tick k from the target of k only: a target message of another
/// tick is counted as rejected and not taken for the target's position.
#[test]
fn a_target_of_another_tick_is_rejected_by_the_coordinator() {
    let cfg = four_hunters();
    let mut bus = InProcBus::new(4);
    let mut task = CoordinatorTask::new(&cfg);
    let target = |k| TargetMsg {
        tick: k,
        position: [0.0, 0.0, 3.0],
        ..TargetMsg::default()
    };
    let mut decide = |bus: &mut InProcBus, k: u64, m: TargetMsg| {
        bus.world().publish_target(&m).expect("bus");
        task.on_tick(&tick(k), &mut bus.coordinator()).expect("bus");
        let mut out = Vec::new();
        bus.world().receive_assignments(&mut out).expect("bus");
        let a = out.pop().expect("an assignment every tick");
        (a.tick, a.target_valid)
    };
    assert_eq!(decide(&mut bus, 0, target(0)), (0, 1));
    assert_eq!(decide(&mut bus, 1, target(0)), (1, 0), "stale target");
    assert_eq!(decide(&mut bus, 2, target(3)), (2, 0), "future target");
    assert_eq!(task.rejected, 2);
}

/// The world's `lost` bits reach the coordinator for every hunter of the largest team: a hunter
/// beyond the 32nd that the world has lost leaves the live set, its neighbours stay.
#[test]
fn a_hunter_the_world_lost_leaves_the_live_set_up_to_the_last_bit() {
    let n = swarmhunt_shared::MAX_HUNTERS;
    let hunters: String = (0..n)
        .map(|i| {
            let (x, y) = ((i % 8) as f64 * 2.0 - 7.0, (i / 8) as f64 * 2.0 - 7.0);
            format!("[[hunters]]\nstart = [{x}, {y}, 3.0]\n")
        })
        .collect();
    let cfg = scenario::parse(
        &format!(
            "name = \"lost-bits\"\n[bounds]\nmin = [-20.0, -20.0, 0.0]\nmax = [20.0, 20.0, 12.0]\n\
             {hunters}[target]\nstart = [0.0, 0.0, 6.0]\n"
        ),
        "lost-bits.toml",
    )
    .expect("valid");
    let mut bus = InProcBus::new(n);
    let mut task = CoordinatorTask::new(&cfg);
    let last = n - 1;
    let mut live_after = |bus: &mut InProcBus, k: u64, lost: u64| {
        let target = TargetMsg {
            tick: k,
            position: [0.0, 0.0, 6.0],
            ..TargetMsg::default()
        };
        bus.world().publish_target(&target).expect("bus");
        task.on_tick(&TickMsg { lost, ..tick(k) }, &mut bus.coordinator())
            .expect("bus");
        let mut out = Vec::new();
        bus.world().receive_assignments(&mut out).expect("bus");
        out.pop().expect("an assignment every tick").live
    };
    let before = live_after(&mut bus, 0, 0);
    assert!(before[..n].iter().all(|&l| l == 1), "all live at first");
    let after = live_after(&mut bus, 1, (1 << 40) | (1 << last));
    assert_eq!((after[40], after[last]), (0, 0), "lost bits 40 and {last}");
    assert_eq!((after[39], after[41]), (1, 1), "the neighbours stay");
}

/// `[links]`: a neighbour state the link loses is counted, and hunter 0 flies on exactly as if
/// that state had never been sent — on the older states it has, moved on to now — deciding every
/// tick. The same fate for the same message, so arrival order cannot matter.
#[test]
fn a_state_the_link_loses_is_counted_and_flown_on_as_if_never_sent() {
    let mut lossy = four_hunters();
    lossy.links.state_loss = 0.4;
    let link = Link::new(lossy.seed, 0, 0.4, 0.0, lossy.control_dt_s);
    let through_link = run_hunter_in(
        &lossy,
        30,
        Arrival::OnTime,
        Arrival::OnTime,
        |_, _| true,
        |_, _| {},
    );
    let kept = |i: u32, j: u64| link.usable_from(i, j).is_some();
    let never_sent = run_hunter_in(
        &four_hunters(),
        30,
        Arrival::OnTime,
        Arrival::OnTime,
        kept,
        |_, _| {},
    );
    assert_eq!(through_link.decisions, never_sent.decisions);
    let dropped = (0..29u64)
        .flat_map(|j| (1..4u32).map(move |i| (i, j)))
        .filter(|&(i, j)| !kept(i, j))
        .count() as u64;
    assert!(dropped > 10, "{dropped}");
    assert_eq!(through_link.lost.states, dropped);
    assert_eq!(
        through_link.rejected,
        Rejected::default(),
        "a loss is no rejection"
    );
    // And the losses matter: with every state it decides otherwise.
    let ideal = run_hunter(30, Arrival::OnTime, Arrival::OnTime, |_, _| {});
    assert_ne!(ideal.decisions, through_link.decisions);
}
