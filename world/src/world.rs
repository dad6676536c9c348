//! [`World`]: the ground truth of a run, advanced one control period at a time.
//!
//! The state and the physics step are here; the sensor model is in `sensing.rs`, the wind in
//! `air.rs`, the referee (collisions, metrics, capture) in `referee.rs`, the drones the world
//! flies itself (the target, the failsafes) in `pilots.rs`, and what the run folder records of
//! a tick in `records.rs`.

mod air;
mod pilots;
mod records;
mod referee;
mod sensing;

use air::Air;
use sensing::Sensor;

use rand_chacha::ChaCha8Rng;
use swarmhunt_shared::clutter::Moving;
use swarmhunt_shared::domain::{Orders, Track};
use swarmhunt_shared::geometry::{Vec3, v3};
use swarmhunt_shared::runfolder::{Collision, Event, RunEvent, UavStatus};
use swarmhunt_shared::scenario::Scenario;
use swarmhunt_shared::{AgentId, seeding};

use crate::downwash::{DownwashScratch, Rotorcraft, downwash_all_with};
use crate::metrics::{CollisionKind, Metrics, MetricsSummary};
use crate::obstacles::Obstacle;
use crate::target::TargetBrain;
use crate::vehicle::{self, AttitudeCmd, VehicleState};

/// Who flies a drone.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Pilot {
    /// Its hunter process, through commands.
    Hunter,
    /// The world's failsafe since `since_s`, anchored where it began; `z_ref` is the altitude
    /// it is descending through.
    Failsafe {
        since_s: f64,
        anchor: Vec3,
        z_ref: f64,
    },
    /// The world's target behaviour.
    Target,
}

#[derive(Debug, Clone)]
pub struct Uav {
    pub name: String,
    pub state: VehicleState,
    pub cmd: AttitudeCmd,
    pub pilot: Pilot,
    pub status: UavStatus,
    /// Downwash felt in the last physics step (m/s², ≤ 0).
    pub downwash_az: f64,
    /// Tick of the last command received (hunters only).
    pub last_cmd_tick: Option<u64>,
}

/// One hunter as the last capture check saw it: the holdable vertex it was judged against (the
/// formation shifted into the flyable box, then pushed clear on the hunter's side, see
/// [`World::holdable_vertex`]) and its distance to it, which the capture tolerance bounds.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Judged {
    /// The hunter's index.
    pub agent: usize,
    pub vertex: Vec3,
    pub distance_m: f64,
}

/// The world of one run. Index 0..n are the hunters, index n the target.
#[derive(Debug)]
pub struct World {
    cfg: Scenario,
    tick: u64,
    uavs: Vec<Uav>,
    obstacles: Vec<Obstacle>,
    brain: TargetBrain,
    rng: ChaCha8Rng,
    metrics: Metrics,
    orders: Option<Orders>,
    events: Vec<Event>,
    /// Pairs (i, j) currently in contact, so a collision is counted once.
    contacts: Vec<(usize, usize)>,
    /// The last capture check's slots, kept for vertices.csv (empty: nobody was judged).
    judged: Vec<Judged>,
    /// Scratch of every physics step, kept so a step allocates nothing: each drone as the
    /// downwash model sees it, and the downwash each feels (m/s²).
    aero: Vec<Rotorcraft>,
    downwash: Vec<f64>,
    downwash_scratch: DownwashScratch,
    /// Per drone, the attitude its last physics step ended at and that attitude's thrust axis:
    /// the next step reuses the axis while the attitude is the same, bit for bit.
    axes: Vec<Option<(Vec3, Vec3)>>,
    /// Every drone's position after the last physics step, side by side for the contact check;
    /// the drones by height (last step's order); the pairs the check judges.
    positions: Vec<Vec3>,
    by_z: Vec<usize>,
    pairs: Vec<(usize, usize)>,
    /// The wind, drawn once per control period.
    air: Air,
    /// Each hunter's sensor: what it misses, how late it is, how its own estimate wanders.
    sensors: Vec<Sensor>,
}

impl World {
    pub fn new(cfg: &Scenario) -> Self {
        let n = cfg.hunters.len();
        let mut uavs: Vec<Uav> = cfg
            .hunters
            .iter()
            .enumerate()
            .map(|(i, h)| Uav {
                name: AgentId::Hunter(i).to_string(),
                state: VehicleState::at_rest(v3(h.start), &cfg.vehicle),
                cmd: AttitudeCmd::default(),
                pilot: Pilot::Hunter,
                status: UavStatus::Alive,
                downwash_az: 0.0,
                last_cmd_tick: None,
            })
            .collect();
        uavs.push(Uav {
            name: "target".to_string(),
            state: VehicleState::at_rest(v3(cfg.target.start), &cfg.vehicle),
            cmd: AttitudeCmd::default(),
            pilot: Pilot::Target,
            status: UavStatus::Alive,
            downwash_az: 0.0,
            last_cmd_tick: None,
        });
        for u in &mut uavs {
            u.cmd.thrust_n = u.state.thrust_n;
        }
        let names = uavs.iter().map(|u| u.name.clone()).collect();
        Self {
            tick: 0,
            obstacles: cfg.obstacles.iter().map(Obstacle::from_spec).collect(),
            brain: TargetBrain::new(&cfg.target.behaviour, v3(cfg.target.start)),
            rng: seeding::stream(cfg.seed, seeding::Stream::World),
            metrics: Metrics::new(
                names,
                n,
                cfg.downwash.tolerance_mps2,
                cfg.formation.capture_tolerance_m,
                cfg.formation.hold_s,
            ),
            orders: None,
            events: Vec::new(),
            contacts: Vec::new(),
            judged: Vec::new(),
            aero: Vec::with_capacity(n + 1),
            downwash: Vec::with_capacity(n + 1),
            downwash_scratch: DownwashScratch::default(),
            axes: vec![None; n + 1],
            positions: Vec::with_capacity(n + 1),
            by_z: Vec::new(),
            pairs: Vec::new(),
            air: Air::new(cfg),
            sensors: (0..n).map(|i| Sensor::new(cfg, i)).collect(),
            uavs,
            cfg: cfg.clone(),
        }
    }

    pub fn tick(&self) -> u64 {
        self.tick
    }

    pub fn time_s(&self) -> f64 {
        self.tick as f64 * self.cfg.control_dt_s
    }

    pub fn hunters(&self) -> usize {
        self.cfg.hunters.len()
    }

    pub fn uavs(&self) -> &[Uav] {
        &self.uavs
    }

    pub fn obstacles(&self) -> &[Obstacle] {
        &self.obstacles
    }

    pub fn target(&self) -> &Uav {
        &self.uavs[self.hunters()]
    }

    pub fn scenario(&self) -> &Scenario {
        &self.cfg
    }

    pub fn metrics(&self) -> MetricsSummary {
        self.metrics.summary()
    }

    pub fn captured(&self) -> bool {
        self.metrics.captured()
    }

    /// Events since the last call (collisions, failsafes, capture), oldest first.
    pub fn take_events(&mut self) -> Vec<Event> {
        std::mem::take(&mut self.events)
    }

    /// Is hunter `i` flown by its own process (not failsafe, not crashed)?
    pub fn is_controlled(&self, i: usize) -> bool {
        self.uavs[i].pilot == Pilot::Hunter && self.uavs[i].status == UavStatus::Alive
    }

    /// The ground station's view of the target.
    pub fn target_track(&self) -> Track {
        let t = &self.target().state;
        Track {
            position: t.position,
            velocity: t.velocity,
        }
    }

    /// The obstacles as they move now.
    pub fn moving_obstacles(&self) -> Vec<Moving> {
        self.obstacles
            .iter()
            .map(|o| Moving::new(o.solid(), o.velocity))
            .collect()
    }

    /// The coordinator's latest orders, for the capture metric: capture is judged against the
    /// vertices the coordinator assigned, so this one piece of the ground truth rests on an
    /// agent's output.
    pub fn set_orders(&mut self, o: Orders) {
        self.orders = Some(o);
    }

    /// The hunters the last capture check judged, in index order: empty before the first
    /// assignment and whenever no formation is in force (see `judge_encirclement`).
    pub fn judged(&self) -> &[Judged] {
        &self.judged
    }

    /// Applies the commands of the current tick (`commands[i]` for hunter i, `None` if it sent
    /// none) and integrates physics to the next tick.
    pub fn advance(&mut self, commands: &[Option<AttitudeCmd>]) {
        self.begin_period(commands);
        for s in 0..self.cfg.physics_substeps() {
            self.substep(s);
        }
        self.end_period();
    }

    /// Starts the control period of the current tick with the commands that are in.
    pub fn begin_period(&mut self, commands: &[Option<AttitudeCmd>]) {
        let t = self.time_s();
        self.air.blow(self.cfg.control_dt_s);
        self.take_commands(commands, t);
        self.fly_autopilots(t, self.cfg.control_dt_s);
    }

    /// The air's velocity this control period (m/s).
    pub fn wind(&self) -> Vec3 {
        self.air.now()
    }

    /// Hunter `i`'s command that arrived during the period (real-time mode): it acts from the
    /// next physics step on, as on a real drone.
    pub fn apply_late_command(&mut self, i: usize, c: &AttitudeCmd) {
        if i < self.cfg.hunters.len() && self.uavs[i].status != UavStatus::Crashed {
            self.accept_command(i, c, self.time_s());
        }
    }

    /// Hunter `i` flies `c` from now on; a drone in failsafe goes back to its hunter.
    fn accept_command(&mut self, i: usize, c: &AttitudeCmd, t: f64) {
        let u = &mut self.uavs[i];
        if u.pilot != Pilot::Hunter {
            let rejoin = RunEvent::Rejoin {
                agent: u.name.clone(),
            };
            self.events.push(rejoin.at(t));
            u.pilot = Pilot::Hunter;
            u.status = UavStatus::Alive;
        }
        u.last_cmd_tick = Some(self.tick);
        u.cmd = *c;
    }

    /// Hands hunter `i`'s drone to the failsafe now (its process is known to be gone).
    pub fn engage_failsafe(&mut self, i: usize, reason: &str) {
        let t = self.time_s();
        let Some(u) = self.uavs.get_mut(i) else {
            return;
        };
        if i >= self.cfg.hunters.len() || u.pilot != Pilot::Hunter || u.status == UavStatus::Crashed
        {
            return;
        }
        u.pilot = Pilot::Failsafe {
            since_s: t,
            anchor: u.state.position,
            z_ref: u.state.position.z,
        };
        u.status = UavStatus::Failsafe;
        let failsafe = RunEvent::Failsafe {
            agent: u.name.clone(),
            reason: reason.to_string(),
        };
        self.events.push(failsafe.at(t));
    }

    /// Physics step `s` of the current control period.
    pub fn substep(&mut self, s: u32) {
        let h = self.cfg.physics_dt_s;
        let ts = self.time_s() + f64::from(s) * h;
        let mut aero = std::mem::take(&mut self.aero);
        aero.clear();
        self.axes.resize(self.uavs.len(), None);
        aero.extend(
            self.uavs
                .iter()
                .zip(&self.axes)
                .map(|(u, kept)| Rotorcraft {
                    position: u.state.position,
                    thrust_axis: match kept {
                        Some((attitude, axis)) if same_bits(attitude, &u.state.attitude) => *axis,
                        _ => u.state.thrust_axis(),
                    },
                    thrust_n: u.state.thrust_n,
                }),
        );
        let mut downwash = std::mem::take(&mut self.downwash);
        // `aero` holds every drone; the model skips the lower drone itself.
        downwash_all_with(
            self.cfg.downwash.model,
            &aero,
            &self.cfg.vehicle,
            &mut downwash,
            &mut self.downwash_scratch,
        );
        let target_index = self.hunters();
        for (i, &dw) in downwash.iter().enumerate() {
            let u = &mut self.uavs[i];
            u.downwash_az = dw;
            let wind = self.air.now();
            let report = vehicle::step(&mut u.state, &u.cmd, dw, wind, h, &self.cfg.vehicle);
            self.axes[i] = Some((u.state.attitude, report.thrust_axis));
            if let Some(speed) = report.touchdown_speed
                && speed > 0.5
                && u.status != UavStatus::Crashed
            {
                let event = RunEvent::Collision(Collision::Ground {
                    agent: u.name.clone(),
                    speed_mps: speed,
                })
                .at(ts + h);
                let kind = CollisionKind::Ground {
                    target: i == target_index,
                };
                self.crash(&[i], kind, event);
            }
        }
        for o in &mut self.obstacles {
            o.advance(h, &self.cfg.bounds);
        }
        self.metrics.record_downwash(&downwash, h);
        (self.aero, self.downwash) = (aero, downwash);
        self.check_collisions(ts + h);
    }

    /// Ends the control period: the world is at the next tick.
    pub fn end_period(&mut self) {
        self.tick += 1;
        self.after_period(self.hunters());
    }

    fn take_commands(&mut self, commands: &[Option<AttitudeCmd>], t: f64) {
        let n = self.hunters();
        let silent_limit = u64::from(self.cfg.failsafe.silent_ticks);
        for i in 0..n {
            if self.uavs[i].status == UavStatus::Crashed {
                continue;
            }
            match commands.get(i).copied().flatten() {
                Some(c) => self.accept_command(i, &c, t),
                None => {
                    let u = &self.uavs[i];
                    // Zero-order hold until the silence is too long, then the failsafe.
                    let silent = self.tick - u.last_cmd_tick.map_or(0, |k| k + 1) + 1;
                    if u.pilot == Pilot::Hunter && silent >= silent_limit {
                        self.engage_failsafe(i, &format!("silent for {silent} ticks"));
                    }
                }
            }
        }
    }
}

/// Are `a` and `b` the same numbers, sign of zero included (`==` takes −0 for +0)?
fn same_bits(a: &Vec3, b: &Vec3) -> bool {
    a.iter()
        .zip(b.iter())
        .all(|(x, y)| x.to_bits() == y.to_bits())
}

#[cfg(test)]
mod tests {
    use super::*;
    use swarmhunt_shared::geometry::arr;
    use swarmhunt_shared::scenario;

    fn one_hunter(extra: &str) -> Scenario {
        scenario::parse(
            &format!(
                "name = \"t\"\n[[hunters]]\nstart = [0.0, 0.0, 5.0]\n[target]\nstart = [5.0, 5.0, 5.0]\n{extra}"
            ),
            "test.toml",
        )
        .expect("valid")
    }

    #[test]
    fn a_silent_hunter_hovers_then_lands() {
        let cfg = one_hunter("");
        let mut w = World::new(&cfg);
        let mut events = Vec::new();
        for _ in 0..20 {
            w.advance(&[None]);
            events.extend(w.take_events());
        }
        assert_eq!(w.uavs()[0].status, UavStatus::Failsafe);
        assert!(
            (w.uavs()[0].state.position.z - 5.0).abs() < 0.1,
            "hovers: {}",
            w.uavs()[0].state.position.z
        );
        for _ in 0..250 {
            w.advance(&[None]);
            events.extend(w.take_events());
        }
        assert_eq!(w.uavs()[0].status, UavStatus::Landed);
        assert_eq!(w.metrics().collisions, 0);
        let kinds: Vec<&str> = events.iter().map(|e| e.event.as_str()).collect();
        assert_eq!(kinds, ["failsafe", "landed"]);
    }

    /// A walking obstacle into a drone that had landed (its process silent): reported as its
    /// own kind, no collision of the team that flies (issue 31, item 6).
    #[test]
    fn a_walker_into_a_landed_drone_is_a_downed_collision_not_the_teams() {
        let cfg = one_hunter(
            "[[obstacles]]\nkind = \"cylinder\"\ncenter = [-9.5, 0.0]\nradius_m = 0.4\n\
             height_m = 8.0\nvelocity = [0.3, 0.0, 0.0]\n",
        );
        let mut w = World::new(&cfg);
        let mut events = Vec::new();
        let mut landed_before_hit = false;
        for _ in 0..400 {
            let was = w.uavs()[0].status;
            w.advance(&[None]);
            events.extend(w.take_events());
            if w.uavs()[0].status == UavStatus::Crashed {
                landed_before_hit = was == UavStatus::Landed;
                break;
            }
        }
        assert!(
            landed_before_hit,
            "the walker must reach the drone on the ground"
        );
        let c = w.metrics().collisions_by_kind;
        assert_eq!((c.downed_obstacle, c.hunter(), c.total()), (1, 0, 0));
        let hit = events
            .iter()
            .find(|e| e.event == "collision")
            .expect("logged");
        let line = serde_json::to_string(hit).expect("json");
        assert!(line.contains(r#""downed":true"#), "{line}");
    }

    #[test]
    fn the_target_flies_its_circle() {
        let cfg = one_hunter(
            "[target.behaviour]\nkind = \"circle\"\ncenter = [3.0, 5.0, 5.0]\nradius_m = 2.0\nspeed_mps = 0.5\n",
        );
        let mut w = World::new(&cfg);
        for _ in 0..300 {
            w.advance(&[Some(AttitudeCmd {
                thrust_n: 1.5 * 9.81,
                ..Default::default()
            })]);
        }
        let p = w.target().state.position;
        let r = (p - Vec3::new(3.0, 5.0, 5.0)).norm();
        assert!((r - 2.0).abs() < 0.2, "radius {r}");
    }

    /// A vertex inside another live hunter's wake column is judged where the hunter holds it,
    /// out of that column, as its goal keeps out of it (issue 31, item 7); before, the capture
    /// check judged the point in the wake, which the hunter never flies to.
    #[test]
    fn a_vertex_in_a_neighbours_wake_is_judged_out_of_it() {
        let cfg = scenario::parse(
            "name = \"t\"\n[[hunters]]\nstart = [7.5, 5.3, 3.5]\n[[hunters]]\nstart = [7.5, 5.0, 6.0]\n\
             [target]\nstart = [5.0, 5.0, 5.0]\n",
            "test.toml",
        )
        .expect("valid");
        let slot = |offset: Vec3| swarmhunt_shared::domain::Slot {
            live: true,
            hold: false,
            offset,
        };
        let (under, above) = (Vec3::new(2.5, 0.3, -1.5), Vec3::new(2.5, 0.0, 1.0));
        let mut w = World::new(&cfg);
        w.set_orders(Orders {
            tick: 0,
            epoch: 1,
            go: true,
            target: None,
            slots: vec![slot(under), slot(above)],
        });
        let hover = Some(AttitudeCmd {
            thrust_n: cfg.vehicle.mass_kg * 9.81,
            ..Default::default()
        });
        w.advance(&[hover, hover]);
        let upper = w.uavs()[1].state.position;
        let judged = w.judged()[0].vertex;
        let raw = w.target().state.position + under;
        let from_axis = |p: Vec3| (p - upper).xy().norm();
        assert!(
            from_axis(raw) < 0.4,
            "the raw vertex is in the wake: {raw:?}"
        );
        let column = cfg.avoidance.r_sens_m - cfg.vehicle.body_radius_m - cfg.planner.margin_m;
        assert!(
            from_axis(judged) >= column - 1e-6,
            "judged {judged:?}, {} m from the upper hunter's axis",
            from_axis(judged)
        );
    }

    #[test]
    fn vertex_rows_are_what_the_capture_check_judged() {
        // The target low over the ground: the raw vertex `target + offset` is under the floor.
        let mut cfg = scenario::parse(
            "name = \"t\"\n[[hunters]]\nstart = [7.0, 5.0, 1.5]\n[target]\nstart = [5.0, 5.0, 1.5]\n",
            "test.toml",
        )
        .expect("valid");
        let offset = Vec3::new(2.0, 0.0, -2.0);
        let raw = v3(cfg.target.start) + offset;
        assert!(
            raw.z < 0.0,
            "the raw vertex should be below the floor: {raw:?}"
        );
        let orders = Orders {
            tick: 0,
            epoch: 1,
            go: true,
            target: None,
            slots: vec![swarmhunt_shared::domain::Slot {
                live: true,
                hold: false,
                offset,
            }],
        };
        let hover = Some(AttitudeCmd {
            thrust_n: cfg.vehicle.mass_kg * 9.81,
            ..Default::default()
        });
        // Nobody is judged before there are orders.
        let mut probe = World::new(&cfg);
        assert!(probe.judged().is_empty() && probe.vertex_rows().is_empty());
        // Where the capture check puts the vertex, found on a first world...
        probe.set_orders(orders.clone());
        probe.advance(&[hover]);
        let vertex = probe.judged()[0].vertex;
        assert!(vertex.z >= cfg.formation.ground_margin_m, "{vertex:?}");
        // ...and a hunter started on it, hovering there until it is captured.
        cfg.hunters[0].start = arr(&vertex);
        let mut w = World::new(&cfg);
        w.set_orders(orders);
        let ticks = (cfg.formation.hold_s / cfg.control_dt_s).ceil() as usize + 5;
        for _ in 0..ticks {
            w.advance(&[hover]);
            let p = w.uavs()[0].state.position;
            let rows = w.vertex_rows();
            assert_eq!(rows.len(), 1);
            let r = &rows[0];
            assert_eq!(
                (r.tick, r.t, r.agent.as_str()),
                (w.tick(), w.time_s(), "hunter-0")
            );
            assert_eq!(r.vertex, arr(&w.judged()[0].vertex));
            assert_eq!(r.distance_m, (p - v3(r.vertex)).norm());
            assert!(r.distance_m < 0.05, "off its vertex by {}", r.distance_m);
            let target = w.target().state.position;
            assert!(
                (p - (target + offset)).norm() > 1.0,
                "the raw vertex is far"
            );
        }
        // Captured although the raw vertex is more than the tolerance away: the metric judged
        // the hunter against the vertex in the rows.
        assert!(w.captured(), "not captured on the recorded vertex");
        assert_eq!(w.records().vertices, w.vertex_rows());
    }

    #[test]
    fn a_drone_under_another_feels_the_wake_and_falls_behind() {
        let cfg = scenario::parse(
            "name = \"t\"\n[[hunters]]\nstart = [0.0, 0.0, 6.0]\n[[hunters]]\nstart = [0.0, 0.0, 5.0]\n\
             [target]\nstart = [5.0, 5.0, 5.0]\n",
            "test.toml",
        )
        .expect("valid");
        let mut w = World::new(&cfg);
        let hover = Some(AttitudeCmd {
            thrust_n: 1.5 * 9.81,
            ..Default::default()
        });
        for _ in 0..5 {
            w.advance(&[hover, hover]);
        }
        assert!(
            w.uavs()[1].downwash_az < -2.0,
            "{}",
            w.uavs()[1].downwash_az
        );
        assert!(w.uavs()[1].state.position.z < 4.9);
        assert!((w.uavs()[0].state.position.z - 6.0).abs() < 1e-6);
    }
}
