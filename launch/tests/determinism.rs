//! Library-level determinism: the world, the hunters and the coordinator over the in-process
//! bus, called in the engine's fixed order, run twice; every state of every tick must be equal
//! to the bit (`f64::to_bits`). Fast and without binaries: the pin under every refactor of the
//! middle floor (the model is rapier's `issue_868_same_machine_determinism.rs`).

use swarmhunt_agents::coordinator::CoordinatorTask;
use swarmhunt_agents::hunter::{HunterTask, Published};
use swarmhunt_agents::timing::NoTimer;
use swarmhunt_launch::engine;
use swarmhunt_shared::Scenario;
use swarmhunt_shared::messages::RUN_RUNNING as RUNNING;
use swarmhunt_shared::messages::{Assignment, V3};
use swarmhunt_shared::runfolder::Event;
use swarmhunt_shared::scenario;
use swarmhunt_shared::transport::InProcBus;
use swarmhunt_world::obstacles::Shape;
use swarmhunt_world::task::WorldTask;
use swarmhunt_world::{Pilot, World};

/// What one tick leaves behind: every number as its bits, and the events as written.
#[derive(Debug, Default, PartialEq)]
struct Tick {
    bits: Vec<u64>,
    events: Vec<String>,
}

impl Tick {
    fn f(&mut self, v: f64) {
        self.bits.push(v.to_bits());
    }
    fn v(&mut self, v: V3) {
        v.into_iter().for_each(|x| self.f(x));
    }
    fn n(&mut self, v: impl Into<u64>) {
        self.bits.push(v.into());
    }

    /// Every UAV (the target included) and every obstacle of the world as it stands.
    fn world(&mut self, w: &World) {
        self.n(w.tick());
        self.f(w.time_s());
        for u in w.uavs() {
            let s = &u.state;
            for x in [s.position, s.velocity, s.attitude] {
                self.v([x.x, x.y, x.z]);
            }
            self.f(s.thrust_n);
            self.f(u.downwash_az);
            for x in [u.cmd.roll, u.cmd.pitch, u.cmd.yaw, u.cmd.thrust_n] {
                self.f(x);
            }
            self.n(u.status as u64);
            self.n(u.last_cmd_tick.unwrap_or(u64::MAX));
            match u.pilot {
                Pilot::Hunter => self.n(0u64),
                Pilot::Target => self.n(1u64),
                Pilot::Failsafe {
                    since_s,
                    anchor,
                    z_ref,
                } => {
                    self.n(2u64);
                    self.f(since_s);
                    self.v([anchor.x, anchor.y, anchor.z]);
                    self.f(z_ref);
                }
            }
        }
        for o in w.obstacles() {
            self.v([o.center.x, o.center.y, o.center.z]);
            self.v([o.velocity.x, o.velocity.y, o.velocity.z]);
            self.f(o.radius_m);
            if let Shape::Cylinder { height_m } = o.shape {
                self.f(height_m);
            }
        }
    }

    /// A hunter's command and V2V state (the stage times are wall clock: left out).
    fn decision(&mut self, d: Option<&Published>) {
        let Some(d) = d else {
            return self.n(u64::MAX);
        };
        let (c, s) = (&d.command, &d.state);
        self.n(c.id);
        self.n(c.tick);
        for x in [c.roll, c.pitch, c.yaw, c.thrust_n] {
            self.f(x);
        }
        self.n(s.id);
        self.n(s.epoch);
        self.n(s.tick);
        self.n(s.heartbeat);
        for x in [s.position, s.velocity, s.next_waypoint] {
            self.v(x);
        }
        self.n(d.holding);
        self.n(d.tangent_rule);
    }

    /// The assignment the world took in (the delivery stamps are wall clock: left out).
    fn assignment(&mut self, a: Option<&Assignment>) {
        let Some(a) = a else {
            return self.n(u64::MAX);
        };
        self.n(a.tick);
        self.n(a.epoch);
        for x in [a.go, a.n_hunters, a.target_valid, a.valid] {
            self.n(x);
        }
        self.v(a.target_position);
        self.v(a.target_velocity);
        a.live.iter().chain(&a.hold).for_each(|x| self.n(*x));
        a.offsets.iter().for_each(|x| self.v(*x));
    }

    fn events(&mut self, events: &[Event]) {
        self.events.extend(
            events
                .iter()
                .map(|e| serde_json::to_string(e).expect("serialises")),
        );
    }
}

/// Flies `cfg` for its ticks in `launch/src/engine.rs`'s order (world begins, hunters in id
/// order, coordinator, world collects and ends), hunter `i` seeded with `hunter_seed(i)`.
/// Returns one [`Tick`] per tick plus the final state, and the world node.
fn fly(cfg: &Scenario, hunter_seed: impl Fn(u32) -> u64) -> (Vec<Tick>, WorldTask) {
    let n = cfg.hunters.len();
    let mut bus = InProcBus::new(n);
    let mut world = WorldTask::new(cfg);
    let mut hunters: Vec<HunterTask> = (0..n as u32)
        .map(|i| {
            let seeded = Scenario {
                seed: hunter_seed(i),
                ..cfg.clone()
            };
            HunterTask::new(&seeded, i)
        })
        .collect();
    let mut coordinator = CoordinatorTask::new(cfg);
    let mut trace = Vec::new();
    for _ in 0..cfg.ticks() {
        let mut t = Tick::default();
        t.world(world.world());
        let tick = world.begin_tick(&mut bus.world(), RUNNING).expect("tick");
        for h in &mut hunters {
            let d = h
                .on_tick(&tick, &mut bus.hunter(h.id() as usize), &mut NoTimer)
                .expect("hunter");
            t.decision(d.as_ref());
        }
        t.events(
            &coordinator
                .on_tick(&tick, &mut bus.coordinator())
                .expect("coordinator"),
        );
        world.collect(&mut bus.world()).expect("collect");
        t.assignment(world.assignment());
        t.events(&world.end_tick());
        trace.push(t);
    }
    let mut last = Tick::default();
    last.world(world.world());
    last.n(world.rejected + coordinator.rejected);
    hunters.iter().for_each(|h| last.n(h.rejected.total()));
    last.events
        .push(serde_json::to_string(&world.world().metrics()).expect("metrics"));
    trace.push(last);
    (trace, world)
}

/// Panics at the first tick where `a` and `b` differ (a whole-trace diff would be unreadable).
fn assert_identical(a: &[Tick], b: &[Tick], what: &str) {
    assert_eq!(a.len(), b.len(), "{what}: tick counts");
    for (k, (x, y)) in a.iter().zip(b).enumerate() {
        if x != y {
            let at = x.bits.iter().zip(&y.bits).position(|(p, q)| p != q);
            panic!(
                "{what}: the runs part at tick {k} (first differing number: {at:?}; events {:?} vs {:?})",
                x.events, y.events
            );
        }
    }
}

/// `name` cut to `ticks` ticks, with its own seed (or `seed`).
fn short(name: &str, seed: Option<u64>, ticks: u64) -> Scenario {
    let mut cfg = scenario::load_seeded(name, seed).expect("built-in scenario");
    cfg.duration_s = ticks as f64 * cfg.control_dt_s;
    assert_eq!(cfg.ticks(), ticks);
    cfg
}

/// A hunter moved: the runs did something worth comparing.
fn assert_flew(trace: &[Tick], world: &WorldTask) {
    let start = &world.world().scenario().hunters[0].start;
    let now = world.world().uavs()[0].state.position;
    let moved =
        ((now.x - start[0]).powi(2) + (now.y - start[1]).powi(2)).sqrt() + (now.z - start[2]).abs();
    assert!(moved > 1.0, "hunter-0 moved only {moved:.2} m");
    assert!(trace.iter().any(|t| !t.events.is_empty()), "no events");
}

/// Built-in scenario1 (obstacle, circling target), 300 ticks: twice, equal to the bit.
#[test]
fn scenario1_twice_is_bit_identical() {
    let cfg = short("scenario1", None, 300);
    let (a, world) = fly(&cfg, |_| cfg.seed);
    let (b, _) = fly(&cfg, |_| cfg.seed);
    assert_flew(&a, &world);
    assert_identical(&a, &b, "scenario1");
}

/// A cluttered family with walking cylinders, one seed of `swarmhunt batch`: twice, equal to
/// the bit (random placement, moving obstacles, their bounces and the dodges included).
#[test]
fn clutter_move05_seed_7_twice_is_bit_identical() {
    let cfg = short("clutter-move05", Some(7), 300);
    assert!(
        cfg.obstacles.len() >= 12,
        "{} obstacles",
        cfg.obstacles.len()
    );
    let (a, world) = fly(&cfg, |_| cfg.seed);
    let (b, _) = fly(&cfg, |_| cfg.seed);
    assert_flew(&a, &world);
    assert_identical(&a, &b, "clutter-move05 seed 7");
}

/// The comparison can fail: one hunter's planner stream moved to another seed is seen.
#[test]
fn one_perturbed_hunter_stream_is_detected() {
    let mut cfg = short("clutter-move05", Some(7), 30);
    // Every tick: a hunter that flies on its plan may draw nothing in 30 ticks.
    cfg.planner.replan = scenario::Replan::EveryTick;
    let (a, _) = fly(&cfg, |_| cfg.seed);
    let (b, _) = fly(&cfg, |i| if i == 2 { cfg.seed + 1 } else { cfg.seed });
    assert_ne!(a, b, "a perturbed hunter stream went unnoticed");
}

/// The driver above is the engine: the in-process engine's run of the same scenario ends with
/// the same metrics and writes the same events (wall time aside).
#[test]
fn the_driver_flies_as_the_engine_does() {
    let cfg = short("scenario1", None, 100);
    let (trace, world) = fly(&cfg, |_| cfg.seed);
    let dir = std::env::temp_dir().join(format!("swarmhunt-determinism-{}", std::process::id()));
    let outcome = engine::run_inproc(&cfg, &dir, &mut |_, _| {}).expect("engine run");
    let written = std::fs::read_to_string(dir.join("events.jsonl")).expect("events.jsonl");
    let _ = std::fs::remove_dir_all(&dir);
    assert_eq!(
        serde_json::to_string(&outcome.summary.metrics).expect("metrics"),
        serde_json::to_string(&world.world().metrics()).expect("metrics"),
    );
    let without_wall = |line: &str| {
        let mut v: serde_json::Value = serde_json::from_str(line).expect("json line");
        v.as_object_mut().expect("object").remove("wall_s");
        v
    };
    let engine_events: Vec<_> = written.lines().map(without_wall).collect();
    let driver_events: Vec<_> = trace[..trace.len() - 1]
        .iter()
        .flat_map(|t| &t.events)
        .map(|l| without_wall(l))
        .collect();
    // The engine adds its own start and end lines around the nodes' events.
    assert_eq!(engine_events.len(), driver_events.len() + 2);
    assert_eq!(engine_events[1..engine_events.len() - 1], driver_events[..]);
}
