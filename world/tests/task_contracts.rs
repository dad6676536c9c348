//! The world node with scripted commands over the in-process bus: what it takes in, what it
//! drops and counts, and what it does with a hunter whose process is gone (SPEC §3). The same
//! node code runs over iceoryx2, so these are the transport-independent contracts.

use swarmhunt_shared::Scenario;
use swarmhunt_shared::messages::Command;
use swarmhunt_shared::messages::RUN_RUNNING as RUNNING;
use swarmhunt_shared::runfolder::Event;
use swarmhunt_shared::scenario;
use swarmhunt_shared::transport::{HunterPort, InProcBus};
use swarmhunt_world::task::WorldTask;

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

/// Hunter `i`'s command for tick `k`: near hover, a different tilt per hunter.
fn command(i: u32, k: u64) -> Command {
    Command {
        id: i,
        tick: k,
        roll: 0.02 * f64::from(i),
        pitch: -0.01 * f64::from(i),
        thrust_n: 14.9,
        ..Command::default()
    }
}

/// Every UAV's position and velocity, as bits.
fn state_bits(task: &WorldTask) -> Vec<u64> {
    task.world()
        .uavs()
        .iter()
        .flat_map(|u| [u.state.position, u.state.velocity])
        .flat_map(|v| [v.x, v.y, v.z])
        .map(f64::to_bits)
        .collect()
}

/// One lockstep tick: `extra`, then every hunter's command; returns the tick's events.
fn tick(task: &mut WorldTask, bus: &mut InProcBus, extra: &[Command]) -> Vec<Event> {
    let k = task
        .begin_tick(&mut bus.world(), RUNNING)
        .expect("bus")
        .tick;
    for c in extra {
        bus.hunter(0).publish_command(c).expect("bus");
    }
    for i in 0..4 {
        bus.hunter(i as usize)
            .publish_command(&command(i, k))
            .expect("bus");
    }
    task.collect(&mut bus.world()).expect("bus");
    task.end_tick()
}

/// Lockstep takes exactly the commands of the current tick from hunters that exist: a command
/// for no hunter, of another tick or with non-finite numbers is dropped and counted, and the
/// world moves as if it had never been sent.
#[test]
fn a_misaddressed_or_wrong_tick_command_is_dropped_and_counted() {
    let cfg = four_hunters();
    let (mut clean, mut noisy) = (WorldTask::new(&cfg), WorldTask::new(&cfg));
    let (mut bus_a, mut bus_b) = (InProcBus::new(4), InProcBus::new(4));
    for k in 0..5u64 {
        tick(&mut clean, &mut bus_a, &[]);
        let strong = |c: Command| Command {
            thrust_n: 25.0,
            roll: 0.3,
            ..c
        };
        let bad = [
            strong(command(4, k)),                 // no hunter 4
            strong(command(0, k + 1)),             // from the future
            strong(command(1, k.wrapping_sub(1))), // stale
            Command {
                pitch: f64::NAN,
                ..command(2, k)
            },
        ];
        tick(&mut noisy, &mut bus_b, &bad);
        assert_eq!(state_bits(&noisy), state_bits(&clean), "tick {k}");
    }
    assert_eq!(clean.rejected, 0);
    assert_eq!(noisy.rejected, 5 * 4);
}

/// Of two commands of one hunter for one tick, the first is flown; the second is not an
/// error (a retransmission), so it is not counted.
#[test]
fn a_second_command_for_the_same_tick_is_ignored_and_not_counted() {
    let cfg = four_hunters();
    let (mut clean, mut twice) = (WorldTask::new(&cfg), WorldTask::new(&cfg));
    let (mut bus_a, mut bus_b) = (InProcBus::new(4), InProcBus::new(4));
    let mut first = command(0, 0);
    first.roll = -0.1;
    tick(&mut clean, &mut bus_a, &[first]);
    tick(&mut twice, &mut bus_b, &[first]);
    let mut alone = WorldTask::new(&cfg);
    tick(&mut alone, &mut InProcBus::new(4), &[]);
    assert_eq!(state_bits(&twice), state_bits(&clean));
    assert_ne!(
        state_bits(&twice),
        state_bits(&alone),
        "the first one was flown"
    );
    assert_eq!(twice.rejected, 0);
}

/// A hunter whose process is found gone goes to the failsafe at once; what it sent before it
/// died is ignored (not counted), the tick completes without it, and its successor's first
/// command hands the drone back. The event lines are the real producers' (events.jsonl).
#[test]
fn a_lost_hunter_goes_to_the_failsafe_and_rejoins_on_its_next_command() {
    let cfg = four_hunters();
    let mut task = WorldTask::new(&cfg);
    let mut bus = InProcBus::new(4);
    let line = |e: &Event| serde_json::to_string(e).expect("json");
    for _ in 0..2 {
        tick(&mut task, &mut bus, &[]);
    }
    // Tick 2: hunter 1 dies; its command of tick 2 arrives after that.
    task.begin_tick(&mut bus.world(), RUNNING).expect("bus");
    for i in [0, 2, 3] {
        bus.hunter(i)
            .publish_command(&command(i as u32, 2))
            .expect("bus");
    }
    task.mark_lost(1);
    bus.hunter(1).publish_command(&command(1, 2)).expect("bus");
    task.collect(&mut bus.world()).expect("bus");
    assert!(
        task.pending()[1].is_none(),
        "a dead process's command was taken"
    );
    assert_eq!(task.rejected, 0);
    assert_eq!(
        task.missing(),
        (vec![], true),
        "waits for no hunter, only the coordinator"
    );
    let events: Vec<String> = task.end_tick().iter().map(line).collect();
    assert_eq!(
        events,
        [r#"{"t":0.2,"wall_s":0.0,"event":"failsafe","agent":"hunter-1","reason":"process gone"}"#]
    );
    assert!(!task.world().is_controlled(1));
    // Tick 3: the respawned hunter 1 sends again.
    let events: Vec<String> = tick(&mut task, &mut bus, &[]).iter().map(line).collect();
    assert!(task.world().is_controlled(1));
    assert!(!task.is_lost(1));
    assert_eq!(
        events,
        [r#"{"t":0.30000000000000004,"wall_s":0.0,"event":"rejoin","agent":"hunter-1"}"#]
    );
}

/// A hunter whose successor said hello from another process, lost and found again in one look
/// at the inbox: what the predecessor still had queued — its command for this tick — is not
/// flown; the successor's is. Before, the predecessor's queued command was taken once the hunter
/// was found again.
#[test]
fn a_replaced_processs_queued_command_is_not_flown() {
    let cfg = four_hunters();
    let mut task = WorldTask::new(&cfg);
    let mut bus = InProcBus::new(4);
    for _ in 0..2 {
        tick(&mut task, &mut bus, &[]);
    }
    let from = |pid: u32, roll: f64| Command {
        pid,
        roll,
        ..command(1, 2)
    };
    task.begin_tick(&mut bus.world(), RUNNING).expect("bus");
    for i in [0, 2, 3] {
        bus.hunter(i)
            .publish_command(&command(i as u32, 2))
            .expect("bus");
    }
    // The predecessor (pid 100) queued its command for tick 2 and died; its successor (pid
    // 200) said hello: the world loses and finds hunter 1 in one call, as its greeting does.
    bus.hunter(1).publish_command(&from(100, 0.3)).expect("bus");
    task.process_replaced(1, 100);
    task.mark_lost(1);
    task.mark_found(1);
    task.collect(&mut bus.world()).expect("bus");
    assert!(
        task.pending()[1].is_none(),
        "the replaced process's command was taken: {:?}",
        task.pending()[1]
    );
    bus.hunter(1)
        .publish_command(&from(200, -0.1))
        .expect("bus");
    task.collect(&mut bus.world()).expect("bus");
    assert_eq!(
        task.pending()[1].map(|c| (c.pid, c.roll)),
        Some((200, -0.1))
    );
    assert_eq!(task.rejected, 0, "not malformed: not counted");
}
