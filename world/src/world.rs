//! [`World`]: the ground truth of a run, advanced one control period at a time.

use rand::RngExt;
use rand_chacha::ChaCha8Rng;
use swarmhunt_shared::geometry::{Vec3, arr, v3};
use swarmhunt_shared::messages::{
    Assignment, Command, Observation, SensedUav, TARGET_ID, TargetMsg, UAV_HUNTER, UAV_TARGET,
    UAV_UNCONTROLLED,
};
use swarmhunt_shared::runfolder::{Event, TrajectoryRow, UavStatus};
use swarmhunt_shared::scenario::Scenario;
use swarmhunt_shared::{MAX_SENSED_OBSTACLES, hunter_name, seeding};

use crate::autopilot;
use crate::downwash::{Rotorcraft, downwash_accel};
use crate::metrics::{CollisionKind, Encirclement, Metrics, MetricsSummary, Slot};
use crate::obstacles::Obstacle;
use crate::target::TargetBrain;
use crate::vehicle::{self, AttitudeCmd, VehicleState};
use swarmhunt_shared::clutter::{
    Flyable, Moving, Repulsion, formation_shift, safe_goal, wake_column,
};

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
    assignment: Option<Assignment>,
    events: Vec<Event>,
    /// Pairs (i, j) currently in contact, so a collision is counted once.
    contacts: Vec<(usize, usize)>,
}

impl World {
    pub fn new(cfg: &Scenario) -> Self {
        let n = cfg.hunters.len();
        let mut uavs: Vec<Uav> = cfg
            .hunters
            .iter()
            .enumerate()
            .map(|(i, h)| Uav {
                name: hunter_name(i),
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
            assignment: None,
            events: Vec::new(),
            contacts: Vec::new(),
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
    pub fn target_msg(&self) -> TargetMsg {
        let t = &self.target().state;
        TargetMsg {
            tick: self.tick,
            t_send_ns: 0,
            position: arr(&t.position),
            velocity: arr(&t.velocity),
        }
    }

    /// Hunter `i`'s onboard view. Draws sensing noise: call for every hunter, in id order,
    /// once per tick, so the noise stream is the same whoever listens.
    pub fn observation(&mut self, i: usize) -> Observation {
        let range = self.cfg.sensing.range_m;
        let noise_p = self.cfg.sensing.noise_m;
        let noise_v = self.cfg.sensing.velocity_noise_mps;
        let n = self.hunters();
        let me = self.uavs[i].state;
        let mut obs = Observation {
            tick: self.tick,
            hunter_id: i as u32,
            position: arr(&(me.position + noise(&mut self.rng, noise_p))),
            velocity: arr(&(me.velocity + noise(&mut self.rng, noise_v))),
            attitude: arr(&me.attitude),
            thrust_n: me.thrust_n,
            ..Observation::default()
        };
        for j in 0..self.uavs.len() {
            if j == i {
                continue;
            }
            let other = self.uavs[j].state;
            let (np, nv) = (noise(&mut self.rng, noise_p), noise(&mut self.rng, noise_v));
            if (other.position - me.position).norm() > range {
                continue;
            }
            let (id, kind) = if j == n {
                obs.target_visible = 1;
                obs.target_position = arr(&(other.position + np));
                obs.target_velocity = arr(&(other.velocity + nv));
                (TARGET_ID, UAV_TARGET)
            } else if self.is_controlled(j) {
                (j as u32, UAV_HUNTER)
            } else {
                (j as u32, UAV_UNCONTROLLED)
            };
            let k = obs.n_uavs as usize;
            obs.uavs[k] = SensedUav {
                id,
                kind,
                position: arr(&(other.position + np)),
                velocity: arr(&(other.velocity + nv)),
            };
            obs.n_uavs += 1;
        }
        // The nearest obstacles first, as many as fit.
        let mut near: Vec<(f64, usize)> = self
            .obstacles
            .iter()
            .enumerate()
            .map(|(k, o)| (o.clearance(&me.position).0, k))
            .filter(|(d, _)| *d <= range)
            .collect();
        near.sort_by(|a, b| a.0.total_cmp(&b.0).then(a.1.cmp(&b.1)));
        for (_, k) in near.into_iter().take(MAX_SENSED_OBSTACLES) {
            obs.obstacles[obs.n_obstacles as usize] = self.obstacles[k].to_sensed();
            obs.n_obstacles += 1;
        }
        obs
    }

    /// The obstacles as they move now.
    pub fn moving_obstacles(&self) -> Vec<Moving> {
        self.obstacles
            .iter()
            .map(|o| Moving::new(o.solid(), o.velocity))
            .collect()
    }

    /// Where hunters may aim: inside the bounds, above the ground margin.
    fn flyable(&self) -> Flyable {
        let c = &self.cfg;
        Flyable::new(
            &c.bounds,
            c.vehicle.body_radius_m,
            c.formation.ground_margin_m,
        )
    }

    /// What a vertex keeps clear of this tick: the obstacles and the target's wake column.
    fn vertex_keep_clear(&self) -> Vec<Moving> {
        let c = &self.cfg;
        let mut keep_clear = self.moving_obstacles();
        if c.avoidance.enabled {
            keep_clear.push(wake_column(
                self.target().state.position,
                c.avoidance.r_sens_m - self.goal_clearance_m(),
            ));
        }
        keep_clear
    }

    /// How far a goal keeps from an obstacle's surface (m): body radius and planner margin.
    fn goal_clearance_m(&self) -> f64 {
        self.cfg.vehicle.body_radius_m + self.cfg.planner.margin_m
    }

    /// Where a hunter can hold the vertex `v`: the same correction the hunters make (inside the
    /// bounds, above the ground margin, clear of `keep_clear`, see [`Self::vertex_keep_clear`]),
    /// so the capture check judges them against the point they can reach.
    pub fn holdable_vertex(&self, v: Vec3, keep_clear: &[Moving]) -> Vec3 {
        safe_goal(
            v,
            &self.flyable(),
            keep_clear,
            self.goal_clearance_m(),
            self.cfg.planner.obstacle_horizon_s,
        )
    }

    /// The latest assignment, for the capture metrics.
    pub fn set_assignment(&mut self, a: &Assignment) {
        self.assignment = Some(*a);
    }

    /// One trajectory row per UAV for the current state.
    pub fn rows(&self) -> Vec<TrajectoryRow> {
        let n = self.hunters();
        self.uavs
            .iter()
            .enumerate()
            .map(|(i, u)| TrajectoryRow {
                t: self.time_s(),
                tick: self.tick,
                agent: u.name.clone(),
                role: if i == n { "target" } else { "hunter" },
                position: arr(&u.state.position),
                velocity: arr(&u.state.velocity),
                attitude: arr(&u.state.attitude),
                thrust_n: u.state.thrust_n,
                downwash_az: u.downwash_az,
                status: u.status,
            })
            .collect()
    }

    /// Applies the commands of the current tick (`commands[i]` for hunter i, `None` if it sent
    /// none) and integrates physics to the next tick.
    pub fn advance(&mut self, commands: &[Option<Command>]) {
        self.begin_period(commands);
        for s in 0..self.cfg.physics_substeps() {
            self.substep(s);
        }
        self.end_period();
    }

    /// Starts the control period of the current tick with the commands that are in.
    pub fn begin_period(&mut self, commands: &[Option<Command>]) {
        let t = self.time_s();
        self.take_commands(commands, t);
        self.fly_autopilots(t, self.cfg.control_dt_s);
    }

    /// A command that arrived during the period (real-time mode): it acts from the next
    /// physics step on, as on a real drone.
    pub fn apply_late_command(&mut self, c: &Command) {
        let i = c.id as usize;
        if i < self.cfg.hunters.len() && self.uavs[i].status != UavStatus::Crashed {
            self.accept_command(i, c, self.time_s());
        }
    }

    /// Hunter `i` flies `c` from now on; a drone in failsafe goes back to its hunter.
    fn accept_command(&mut self, i: usize, c: &Command, t: f64) {
        let u = &mut self.uavs[i];
        if u.pilot != Pilot::Hunter {
            self.events
                .push(Event::new(t, "rejoin").with("agent", u.name.clone()));
            u.pilot = Pilot::Hunter;
            u.status = UavStatus::Alive;
        }
        u.last_cmd_tick = Some(self.tick);
        u.cmd = AttitudeCmd {
            roll: c.roll,
            pitch: c.pitch,
            yaw: c.yaw,
            thrust_n: c.thrust_n,
        };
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
        self.events.push(
            Event::new(t, "failsafe")
                .with("agent", u.name.clone())
                .with("reason", reason),
        );
    }

    /// Physics step `s` of the current control period.
    pub fn substep(&mut self, s: u32) {
        let h = self.cfg.physics_dt_s;
        let ts = self.time_s() + f64::from(s) * h;
        let aero: Vec<Rotorcraft> = self
            .uavs
            .iter()
            .map(|u| Rotorcraft {
                position: u.state.position,
                thrust_axis: u.state.thrust_axis(),
                thrust_n: u.state.thrust_n,
            })
            .collect();
        let mut downwash = vec![0.0; self.uavs.len()];
        let target_index = self.hunters();
        for (i, u) in self.uavs.iter_mut().enumerate() {
            // `aero` holds every drone; the model skips the lower drone itself.
            downwash[i] =
                downwash_accel(self.cfg.downwash.model, &aero[i], &aero, &self.cfg.vehicle);
            u.downwash_az = downwash[i];
            let report = vehicle::step(&mut u.state, &u.cmd, downwash[i], h, &self.cfg.vehicle);
            if let Some(speed) = report.touchdown_speed
                && speed > 0.5
                && u.status != UavStatus::Crashed
            {
                u.status = UavStatus::Crashed;
                u.cmd = AttitudeCmd::default();
                self.metrics.collisions.record(CollisionKind::Ground {
                    target: i == target_index,
                });
                self.events.push(
                    Event::new(ts + h, "collision")
                        .with("kind", "ground")
                        .with("agent", u.name.clone())
                        .with("speed_mps", speed),
                );
            }
        }
        for o in &mut self.obstacles {
            o.advance(h, &self.cfg.bounds);
        }
        self.metrics.record_downwash(&downwash, h);
        self.check_collisions(ts + h);
    }

    /// Ends the control period: the world is at the next tick.
    pub fn end_period(&mut self) {
        self.tick += 1;
        self.after_period(self.hunters());
    }

    fn take_commands(&mut self, commands: &[Option<Command>], t: f64) {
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

    /// The target's behaviour and every failsafe drone, flown by the world's autopilot.
    fn fly_autopilots(&mut self, t: f64, dt: f64) {
        let n = self.hunters();
        let hunters: Vec<Vec3> = self.uavs[..n].iter().map(|u| u.state.position).collect();
        let me = self.uavs[n].state;
        let r = self.brain.reference(
            t,
            dt,
            me.position,
            &hunters,
            &self.obstacles,
            &self.cfg.bounds,
            &mut self.rng,
        );
        if self.uavs[n].status != UavStatus::Crashed {
            // The target is a drone too: it keeps inside the flyable box and clear of obstacles
            // with the same law as the hunters, sliding along a surface rather than into it.
            let v = &self.cfg.vehicle;
            let flyable = Flyable::new(&self.cfg.bounds, v.body_radius_m, v.body_radius_m + 0.5);
            let obstacles = self.moving_obstacles();
            let a = &self.cfg.avoidance;
            let repulsion = Repulsion::new(a, v.body_radius_m, dt + v.attitude_tau_s);
            let avoid = repulsion.accel(me.position, me.velocity, &obstacles);
            self.uavs[n].cmd = autopilot::track_avoiding(
                &me,
                flyable.clamp(r.position),
                r.velocity,
                autopilot::Avoiding {
                    accel: avoid,
                    obstacles: &obstacles,
                    range_m: a.obstacle_range_m,
                },
                v,
                self.cfg
                    .target
                    .behaviour
                    .speed_mps()
                    .map_or(1.0, |s| 1.5 * s + 0.3),
            );
        }
        let fs = &self.cfg.failsafe;
        for u in &mut self.uavs[..n] {
            let Pilot::Failsafe {
                since_s,
                anchor,
                z_ref,
            } = u.pilot
            else {
                continue;
            };
            if u.status == UavStatus::Crashed || u.status == UavStatus::Landed {
                u.cmd = AttitudeCmd::default();
                continue;
            }
            let descending = t - since_s >= fs.hover_s;
            // Below 1 m the descent slows to a flare so the touchdown stays gentle.
            let rate = if z_ref < 1.0 {
                fs.descend_mps.min(0.25)
            } else {
                fs.descend_mps
            };
            let (z_ref, v_ref) = if descending {
                ((z_ref - rate * dt).max(-0.1), Vec3::new(0.0, 0.0, -rate))
            } else {
                (z_ref, Vec3::zeros())
            };
            u.pilot = Pilot::Failsafe {
                since_s,
                anchor,
                z_ref,
            };
            u.cmd = autopilot::track(
                &u.state,
                Vec3::new(anchor.x, anchor.y, z_ref),
                v_ref,
                &self.cfg.vehicle,
            );
            if u.state.on_ground() && descending {
                u.status = UavStatus::Landed;
                u.cmd = AttitudeCmd::default();
                self.events
                    .push(Event::new(t, "landed").with("agent", u.name.clone()));
            }
        }
    }

    fn check_collisions(&mut self, t: f64) {
        let body = self.cfg.vehicle.body_radius_m;
        let m = self.uavs.len();
        for i in 0..m {
            for j in i + 1..m {
                let (a, b) = (&self.uavs[i], &self.uavs[j]);
                let d = (a.state.position - b.state.position).norm();
                let touching = d < 2.0 * body
                    && a.status != UavStatus::Crashed
                    && b.status != UavStatus::Crashed;
                // Two drones idle on the ground next to each other are not a collision.
                let parked = a.state.on_ground() && b.state.on_ground();
                let known = self.contacts.iter().position(|c| *c == (i, j));
                match (touching && !parked, known) {
                    (true, None) => {
                        self.contacts.push((i, j));
                        self.metrics.collisions.record(CollisionKind::Uav {
                            with_target: j == m - 1,
                        });
                        self.events.push(
                            Event::new(t, "collision")
                                .with("kind", "uav")
                                .with("agents", vec![a.name.clone(), b.name.clone()])
                                .with("distance_m", d),
                        );
                        for k in [i, j] {
                            self.uavs[k].status = UavStatus::Crashed;
                            self.uavs[k].cmd = AttitudeCmd::default();
                        }
                    }
                    (false, Some(idx)) => {
                        self.contacts.swap_remove(idx);
                    }
                    _ => {}
                }
            }
        }
        for (i, u) in self.uavs.iter_mut().enumerate() {
            if u.status == UavStatus::Crashed {
                continue;
            }
            for (k, o) in self.obstacles.iter().enumerate() {
                if o.clearance(&u.state.position).0 < body {
                    u.status = UavStatus::Crashed;
                    u.cmd = AttitudeCmd::default();
                    self.metrics
                        .collisions
                        .record(CollisionKind::Obstacle { target: i == m - 1 });
                    self.events.push(
                        Event::new(t, "collision")
                            .with("kind", "obstacle")
                            .with("agent", u.name.clone())
                            .with("obstacle", k),
                    );
                    break;
                }
            }
        }
    }

    /// Metrics at the end of a control period.
    fn after_period(&mut self, n: usize) {
        let t = self.time_s();
        let m = self.uavs.len();
        for i in 0..m {
            for j in i + 1..m {
                let d = (self.uavs[i].state.position - self.uavs[j].state.position).norm();
                self.metrics.record_separation(d);
            }
        }
        let body = self.cfg.vehicle.body_radius_m;
        for u in &self.uavs[..n] {
            for o in &self.obstacles {
                self.metrics
                    .record_clearance(o.clearance(&u.state.position).0 - body);
            }
        }
        let positions: Vec<Vec3> = self.uavs[..n].iter().map(|u| u.state.position).collect();
        self.metrics.record_positions(&positions);

        let target = self.target().state.position;
        // Every hunter the coordinator counts as live must be flying its vertex, and the target
        // must still be flying: a crashed target or hunter is no encirclement.
        let target_flying = self.target().status == UavStatus::Alive;
        // The same whole-formation shift the hunters make (see `clutter::formation_shift`).
        let shift = self.assignment.as_ref().map_or(Vec3::zeros(), |a| {
            formation_shift(target, &a.live_offsets(), &self.flyable())
        });
        let keep_clear = self.vertex_keep_clear();
        let slots: Vec<Slot> = match &self.assignment {
            Some(a) if target_flying && (0..n).all(|i| a.live[i] == 0 || self.is_controlled(i)) => {
                (0..n)
                    .filter(|&i| a.live[i] == 1)
                    .map(|i| Slot {
                        position: positions[i],
                        vertex: self
                            .holdable_vertex(target + v3(a.offsets[i]) + shift, &keep_clear),
                    })
                    .collect()
            }
            _ => Vec::new(),
        };
        let live = slots.len();
        match self.metrics.record_encirclement(t, &target, &slots) {
            Some(Encirclement::Captured { since }) => self.events.push(
                Event::new(t, "capture")
                    .with("capture_time_s", since)
                    .with("hunters", live),
            ),
            Some(Encirclement::Recaptured { since }) => self.events.push(
                Event::new(t, "recapture")
                    .with("since_s", since)
                    .with("hunters", live),
            ),
            Some(Encirclement::Lost) => self.events.push(Event::new(t, "encirclement_lost")),
            None => {}
        }
    }
}

fn noise(rng: &mut ChaCha8Rng, std: f64) -> Vec3 {
    if std <= 0.0 {
        return Vec3::zeros();
    }
    // Sum of uniforms: cheap, bounded, close enough to Gaussian (Irwin–Hall with 4 terms).
    let mut one =
        || (0..4).map(|_| rng.random_range(-1.0..1.0)).sum::<f64>() * (3.0f64 / 4.0).sqrt();
    Vec3::new(one(), one(), one()) * std
}

#[cfg(test)]
mod tests {
    use super::*;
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

    #[test]
    fn the_target_flies_its_circle() {
        let cfg = one_hunter(
            "[target.behaviour]\nkind = \"circle\"\ncenter = [3.0, 5.0, 5.0]\nradius_m = 2.0\nspeed_mps = 0.5\n",
        );
        let mut w = World::new(&cfg);
        for _ in 0..300 {
            w.advance(&[Some(Command {
                thrust_n: 1.5 * 9.81,
                ..Default::default()
            })]);
        }
        let p = w.target().state.position;
        let r = (p - Vec3::new(3.0, 5.0, 5.0)).norm();
        assert!((r - 2.0).abs() < 0.2, "radius {r}");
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
        let hover = Some(Command {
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
