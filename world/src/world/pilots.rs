//! The drones no hunter process flies, flown by the world's autopilot: the target, after its
//! behaviour, and every hunter's drone in its failsafe (hover, descend, land).

use swarmhunt_shared::clutter::{Flyable, Repulsion};
use swarmhunt_shared::geometry::Vec3;
use swarmhunt_shared::runfolder::{RunEvent, UavStatus};

use super::{Pilot, World};
use crate::autopilot;
use crate::vehicle::AttitudeCmd;

impl World {
    /// The target's behaviour and every failsafe drone, flown by the world's autopilot.
    pub(super) fn fly_autopilots(&mut self, t: f64, dt: f64) {
        self.fly_target(t, dt);
        self.fly_failsafes(t, dt);
    }

    /// The target's behaviour sets its reference; the autopilot tracks it unless it crashed.
    fn fly_target(&mut self, t: f64, dt: f64) {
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
        if self.uavs[n].status == UavStatus::Crashed {
            return;
        }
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

    /// Every drone in failsafe hovers at its anchor for `failsafe.hover_s`, then descends and
    /// lands; once landed or crashed its motors stay off.
    fn fly_failsafes(&mut self, t: f64, dt: f64) {
        let n = self.hunters();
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
                let landed = RunEvent::Landed {
                    agent: u.name.clone(),
                };
                self.events.push(landed.at(t));
            }
        }
    }
}
