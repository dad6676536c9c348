//! The observation vector of one hunter: only what its process is handed (its observation of
//! the tick and the coordinator's newest orders), in a fixed layout padded with masks, so one
//! policy serves every team size and clutter. The layout is [`names`]; its documentation is
//! docs/guide/12-learning-to-hunt.md.

use swarmhunt_shared::domain::{DroneKind, Orders, Perception};
use swarmhunt_shared::geometry::{Solid, Vec3};

/// The sizes of the padded parts.
#[derive(Debug, Clone, Copy)]
pub struct Layout {
    /// The nearest sensed drones (hunters and drones nobody flies; the target has its own part).
    pub neighbours: usize,
    /// The nearest sensed obstacles.
    pub obstacles: usize,
}

const OWN: [&str; 10] = [
    "own.x",
    "own.y",
    "own.z",
    "own.vx",
    "own.vy",
    "own.vz",
    "own.roll",
    "own.pitch",
    "own.yaw",
    "own.thrust_g",
];
const TARGET: [&str; 8] = [
    "target.seen",
    "target.known",
    "target.dx",
    "target.dy",
    "target.dz",
    "target.vx",
    "target.vy",
    "target.vz",
];
const ORDERS: [&str; 7] = [
    "orders.valid",
    "orders.live",
    "orders.go",
    "orders.hold",
    "vertex.dx",
    "vertex.dy",
    "vertex.dz",
];
const NEIGHBOUR: [&str; 8] = [
    "mask",
    "dx",
    "dy",
    "dz",
    "dvx",
    "dvy",
    "dvz",
    "uncontrolled",
];
const OBSTACLE: [&str; 10] = [
    "mask", "gap", "nx", "ny", "nz", "vx", "vy", "vz", "cylinder", "radius",
];

impl Layout {
    pub fn len(&self) -> usize {
        OWN.len()
            + TARGET.len()
            + ORDERS.len()
            + self.neighbours * NEIGHBOUR.len()
            + self.obstacles * OBSTACLE.len()
    }

    /// Every entry's name, in order (`neighbour[0].dx`, …).
    pub fn names(&self) -> Vec<String> {
        let mut out: Vec<String> = OWN
            .iter()
            .chain(&TARGET)
            .chain(&ORDERS)
            .map(|s| s.to_string())
            .collect();
        for k in 0..self.neighbours {
            out.extend(NEIGHBOUR.iter().map(|n| format!("neighbour[{k}].{n}")));
        }
        for k in 0..self.obstacles {
            out.extend(OBSTACLE.iter().map(|n| format!("obstacle[{k}].{n}")));
        }
        out
    }

    /// Hunter `me`'s observation, appended to `out` (`len()` entries). Without a perception
    /// (none arrived: it crashed) everything is 0. Relative vectors are "theirs − mine" (m,
    /// m/s), in the world frame; `gravity_n` is the hunter's weight (N), so thrust reads in g.
    pub fn write(
        &self,
        me: usize,
        seen: Option<&Perception>,
        orders: Option<&Orders>,
        weight_n: f64,
        out: &mut Vec<f32>,
    ) {
        let start = out.len();
        out.resize(start + self.len(), 0.0);
        let Some(s) = seen else { return };
        let o = &mut out[start..];
        let p = s.own.position;
        let v = s.own.velocity;
        let mut at = 0;
        let mut put = |xs: &[f64]| {
            for x in xs {
                o[at] = *x as f32;
                at += 1;
            }
        };
        put(&[p.x, p.y, p.z, v.x, v.y, v.z]);
        put(&[
            s.attitude.x,
            s.attitude.y,
            s.attitude.z,
            s.thrust_n / weight_n,
        ]);
        // The target: sensed, or else as the coordinator last heard of it.
        let target = s.target.or_else(|| orders.and_then(|o| o.target));
        match target {
            Some(t) => {
                let d = t.position - p;
                let seen = if s.target.is_some() { 1.0 } else { 0.0 };
                put(&[seen, 1.0, d.x, d.y, d.z]);
                put(&[t.velocity.x, t.velocity.y, t.velocity.z]);
            }
            None => put(&[0.0; 8]),
        }
        let slot = orders.and_then(|o| o.slot(me).map(|slot| (o, slot)));
        match slot {
            Some((o, slot)) => {
                let flag = |b: bool| if b { 1.0 } else { 0.0 };
                put(&[1.0, flag(slot.live), flag(o.go), flag(slot.hold)]);
                match target {
                    Some(t) => {
                        let d = t.position + slot.offset - p;
                        put(&[d.x, d.y, d.z]);
                    }
                    None => put(&[0.0; 3]),
                }
            }
            None => put(&[0.0; 7]),
        }
        // The nearest drones, nearest first (ties by id, so the order is fixed).
        let mut drones: Vec<(f64, u32, Vec3, Vec3, bool)> = s
            .drones
            .iter()
            .filter(|d| d.kind != DroneKind::Target)
            .map(|d| {
                let dp = d.track.position - p;
                let dv = d.track.velocity - v;
                (dp.norm(), d.id, dp, dv, d.kind == DroneKind::Uncontrolled)
            })
            .collect();
        drones.sort_by(|a, b| a.0.total_cmp(&b.0).then(a.1.cmp(&b.1)));
        for k in 0..self.neighbours {
            match drones.get(k) {
                Some(&(_, _, dp, dv, uncontrolled)) => {
                    put(&[1.0, dp.x, dp.y, dp.z, dv.x, dv.y, dv.z]);
                    put(&[if uncontrolled { 1.0 } else { 0.0 }]);
                }
                None => put(&[0.0; 8]),
            }
        }
        // The obstacles by the gap to their surface, with the surface's outward normal.
        let mut obstacles: Vec<(f64, Vec3, Vec3, bool, f64)> = s
            .obstacles
            .iter()
            .map(|m| {
                let (gap, normal) = m.solid.clearance(&p);
                let (cylinder, radius) = match m.solid {
                    Solid::Cylinder { radius_m, .. } => (true, radius_m),
                    Solid::Sphere { radius_m, .. } => (false, radius_m),
                };
                (gap, normal, m.velocity, cylinder, radius)
            })
            .collect();
        obstacles.sort_by(|a, b| a.0.total_cmp(&b.0));
        for k in 0..self.obstacles {
            match obstacles.get(k) {
                Some(&(gap, n, w, cylinder, radius)) => {
                    put(&[1.0, gap, n.x, n.y, n.z, w.x, w.y, w.z]);
                    put(&[if cylinder { 1.0 } else { 0.0 }, radius]);
                }
                None => put(&[0.0; 10]),
            }
        }
        debug_assert_eq!(at, self.len());
    }
}
