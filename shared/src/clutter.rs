//! What every drone — hunter or target — does about clutter, in one place: moving obstacles are
//! predicted over a horizon (their swept volume), goals are kept inside the flyable box and out of
//! that swept volume, and obstacles repel with the closing speed taken into account.
//!
//! Beyond the paper, which treats obstacles as static in each planning step: a cylinder that
//! walks at 0.8 m/s covers more than a drone's braking distance in one second, so reacting to where
//! it is now is too late. Pure functions: the hunters call them with what they sense, the world
//! with the truth (for the target and for the capture check), and both get the same answers.

use crate::geometry::{Solid, Vec3};
use crate::scenario::{AvoidanceCfg, Bounds};

/// An obstacle and its velocity (m/s).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Moving {
    pub solid: Solid,
    pub velocity: Vec3,
}

impl Moving {
    pub fn new(solid: Solid, velocity: Vec3) -> Self {
        Self { solid, velocity }
    }

    pub fn is_moving(&self) -> bool {
        self.velocity.norm_squared() > 1e-12
    }

    /// The solid moved by `d` (a cylinder only horizontally: it stands on the ground).
    pub fn translated(&self, d: Vec3) -> Solid {
        match self.solid {
            Solid::Cylinder {
                center,
                radius_m,
                height_m,
            } => Solid::Cylinder {
                center: center + Vec3::new(d.x, d.y, 0.0),
                radius_m,
                height_m,
            },
            Solid::Sphere { center, radius_m } => Solid::Sphere {
                center: center + d,
                radius_m,
            },
        }
    }

    /// Where it will be after `t` s.
    pub fn at(&self, t: f64) -> Solid {
        self.translated(self.velocity * t)
    }

    /// Clearance (negative inside) and outward normal of the volume the obstacle sweeps in the
    /// next `horizon_s` seconds. Beside its path the normal is perpendicular to the motion, so a
    /// point pushed out along it steps aside instead of running ahead of the obstacle.
    pub fn swept_clearance(&self, p: &Vec3, horizon_s: f64) -> (f64, Vec3) {
        let sweep = self.velocity * horizon_s.max(0.0);
        let len2 = match self.solid {
            Solid::Cylinder { .. } => sweep.x * sweep.x + sweep.y * sweep.y,
            Solid::Sphere { .. } => sweep.norm_squared(),
        };
        if len2 < 1e-12 {
            return self.solid.clearance(p);
        }
        // The nearest copy along the sweep: the closest point of the centre's path to `p`
        // (horizontally for a cylinder, whose clearance depends on z only through its top).
        let rel = match self.solid {
            Solid::Cylinder { center, .. } => {
                let rel = p - center;
                Vec3::new(rel.x, rel.y, 0.0)
            }
            Solid::Sphere { center, .. } => p - center,
        };
        let s = (rel.dot(&sweep) / len2).clamp(0.0, 1.0);
        let (gap, normal) = self.translated(sweep * s).clearance(p);
        // On the path's axis the nearest copy gives no direction: step away from where the
        // obstacle is now.
        let off_axis = rel - sweep * s;
        if off_axis.norm() < 1e-6 && rel.norm() > 1e-6 {
            return (gap, rel / rel.norm());
        }
        (gap, normal)
    }

    /// How `p` lies off the path of the obstacle's centre over the next `horizon_s`: the part
    /// of `p − centre` across the motion (horizontal only, for a cylinder).
    fn across_path(&self, p: &Vec3, horizon_s: f64) -> Vec3 {
        let (center, horizontal) = match self.solid {
            Solid::Cylinder { center, .. } => (center, true),
            Solid::Sphere { center, .. } => (center, false),
        };
        let mut rel = p - center;
        let mut sweep = self.velocity * horizon_s.max(0.0);
        if horizontal {
            rel.z = 0.0;
            sweep.z = 0.0;
        }
        let len2 = sweep.norm_squared();
        if len2 < 1e-12 {
            return rel;
        }
        rel - sweep * (rel.dot(&sweep) / len2)
    }

    /// `p` mirrored to the side of the obstacle's path where `holder` is, if it lies on the
    /// other side (across the plane through the path facing the holder; the mirror image is as
    /// far from the path, so it is as deep inside). Points on the path are their own images
    /// (but for 10 µm toward the holder, so that the push out goes sideways, not ahead of the
    /// obstacle): the point a drone holds moves continuously as the obstacle walks through its
    /// vertex.
    pub fn toward_side_of(&self, p: Vec3, holder: &Vec3, horizon_s: f64) -> Vec3 {
        const OFF_PATH_M: f64 = 1e-5;
        let mine = self.across_path(holder, horizon_s);
        let n = mine.norm();
        if n < 1e-9 {
            return p;
        }
        let side = mine / n;
        let off = self.across_path(&p, horizon_s).dot(&side);
        if off < OFF_PATH_M {
            p + side * (off.abs().max(OFF_PATH_M) - off)
        } else {
            p
        }
    }
}

/// The column below a drone at `p` in which its wake is felt, as an obstacle for goals: a
/// cylinder from the ground up to the drone, `radius_m` wide (the avoidance cylinder's radius less
/// the goal clearance, so that a goal pushed out of it lands outside the avoidance cylinder).
/// It stands still: the goals it guards move with the drone.
pub fn wake_column(p: Vec3, radius_m: f64) -> Moving {
    Moving::new(
        Solid::Cylinder {
            center: Vec3::new(p.x, p.y, 0.0),
            radius_m: radius_m.max(0.05),
            height_m: p.z.max(0.0),
        },
        Vec3::zeros(),
    )
}

/// The wake columns of the drones at `neighbours` that a goal at `goal` keeps clear of: each
/// within the avoidance cylinder's half-height of the goal (a column stands on the ground and
/// reaches `half_height` above its drone), `radius_m` wide. One rule for the hunters, which
/// keep their goals out of their neighbours' wakes, and the capture check, which judges them
/// against the point they can hold.
pub fn neighbour_wakes(
    goal: Vec3,
    neighbours: impl IntoIterator<Item = Vec3>,
    radius_m: f64,
    half_height_m: f64,
) -> impl Iterator<Item = Moving> {
    neighbours
        .into_iter()
        .filter(move |p| (p.z - goal.z).abs() < half_height_m)
        .map(move |p| wake_column(p + Vec3::new(0.0, 0.0, half_height_m), radius_m))
}

/// The floor under a drone at `p`, as an obstacle the repulsion understands: a sphere so large
/// (1 km) that under the drone it is the plane `z = floor_z` to well under a millimetre.
pub fn floor_under(p: Vec3, floor_z: f64) -> Moving {
    const R: f64 = 1000.0;
    Moving::new(
        Solid::Sphere {
            center: Vec3::new(p.x, p.y, floor_z - R),
            radius_m: R,
        },
        Vec3::zeros(),
    )
}

/// The box a drone may aim for: the bounds less the body radius on every side, and at least
/// `ground_margin_m` above the floor.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Flyable {
    pub min: Vec3,
    pub max: Vec3,
}

impl Flyable {
    pub fn new(bounds: &Bounds, body_radius_m: f64, ground_margin_m: f64) -> Self {
        let lo = Vec3::new(
            bounds.min[0] + body_radius_m,
            bounds.min[1] + body_radius_m,
            bounds.min[2] + ground_margin_m.max(body_radius_m),
        );
        let hi = Vec3::new(
            bounds.max[0] - body_radius_m,
            bounds.max[1] - body_radius_m,
            bounds.max[2] - body_radius_m,
        );
        // A box too small to fly in collapses to its middle rather than inverting.
        let mid = (lo + hi) / 2.0;
        Self {
            min: lo.zip_map(&mid, |l, m| if l <= m { l } else { m }),
            max: hi.zip_map(&mid, |h, m| if h >= m { h } else { m }),
        }
    }

    pub fn clamp(&self, p: Vec3) -> Vec3 {
        Vec3::new(
            p.x.max(self.min.x).min(self.max.x),
            p.y.max(self.min.y).min(self.max.y),
            p.z.max(self.min.z).min(self.max.z),
        )
    }
}

/// How far to move a whole formation so that every vertex `target + offset` lies inside the
/// flyable box, per axis (a formation taller than the box is centred in it). Moving the
/// formation as one keeps every pair of vertices as far apart as the orientation made them:
/// clamping vertices one by one would squash a pair stacked 4 m apart into each other's wake.
/// The shift is at most a quarter of the formation's radius per axis, which keeps the target
/// inside the hull of every platonic solid (the tetrahedron's inradius is a third of its
/// radius); what is left over is clamped vertex by vertex (`safe_goal`).
pub fn formation_shift(target: Vec3, offsets: &[Vec3], flyable: &Flyable) -> Vec3 {
    let mut shift = Vec3::zeros();
    if offsets.is_empty() {
        return shift;
    }
    let limit = 0.25 * offsets.iter().map(|o| o.norm()).fold(0.0, f64::max);
    for a in 0..3 {
        let lo = offsets.iter().map(|o| o[a]).fold(f64::INFINITY, f64::min) + target[a];
        let hi = offsets
            .iter()
            .map(|o| o[a])
            .fold(f64::NEG_INFINITY, f64::max)
            + target[a];
        let (min, max) = (flyable.min[a], flyable.max[a]);
        shift[a] = if hi - lo > max - min {
            (min + max) / 2.0 - (lo + hi) / 2.0
        } else if lo < min {
            min - lo
        } else if hi > max {
            max - hi
        } else {
            0.0
        };
        shift[a] = shift[a].clamp(-limit, limit);
    }
    shift
}

/// How far outside an obstacle's keep-clear zone a drone still counts as beside it, for
/// [`safe_goal`]'s choice of side: a hunter holding a pushed-out vertex sits on the zone's edge,
/// give or take the capture tolerance. A drone farther off keeps the nearest point: mirroring
/// a point round an obstacle the drone is nowhere near can throw it onto another one.
const BESIDE_M: f64 = 1.0;

/// `goal` inside the flyable box and `clearance_m` clear of what every obstacle sweeps in the
/// next `horizon_s` (a few passes settle overlapping obstacles; the box has the last word).
/// A formation vertex below the ground margin, outside the bounds or inside an obstacle is moved
/// to the nearest point a drone can hold; the world's capture check uses the same vertex.
///
/// The point is pushed out on the side of the obstacle where `holder` (the drone that is to
/// hold it) is: see [`Moving::toward_side_of`]. Without this, a vertex that an obstacle walks
/// through is pushed out on one side and then, once it crosses the obstacle's path, on the
/// other: its hunter, 2 m off, has to fly round the obstacle while the rest of the formation
/// waits (measured: most of the misses of 16 hunters among walking cylinders).
pub fn safe_goal(
    goal: Vec3,
    holder: Vec3,
    flyable: &Flyable,
    obstacles: &[Moving],
    clearance_m: f64,
    horizon_s: f64,
) -> Vec3 {
    let worst_gap = |p: &Vec3| {
        obstacles
            .iter()
            .map(|o| o.swept_clearance(p, horizon_s).0)
            .fold(f64::INFINITY, f64::min)
    };
    let mut g = flyable.clamp(goal);
    // Where the clearance cannot be had (a gap narrower than twice the clearance), the passes
    // bounce between the sides: keep the roomiest point seen, not the last.
    let mut best = (worst_gap(&g), g);
    for _ in 0..6 {
        let mut moved = false;
        for o in obstacles {
            if o.swept_clearance(&g, horizon_s).0 < clearance_m {
                if o.swept_clearance(&holder, horizon_s).0 < clearance_m + BESIDE_M {
                    g = o.toward_side_of(g, &holder, horizon_s);
                }
                let (gap, normal) = o.swept_clearance(&g, horizon_s);
                g += normal * (clearance_m - gap).max(0.0);
                moved = true;
            }
        }
        g = flyable.clamp(g);
        if !moved {
            return g;
        }
        let gap = worst_gap(&g);
        if gap > best.0 {
            best = (gap, g);
        }
    }
    best.1
}

/// Damping of the motion along an obstacle's normal inside the repulsion's range (1/s).
const DAMPING_PER_S: f64 = 2.0;

/// Where the obstacle repulsion's bump starts falling (fraction of its range).
pub const OBSTACLE_BUMP_START: f64 = 0.3;

/// The share of the repulsion's range that a standing obstacle keeps against a drone that does
/// not close on it, and the closing speed at which it has the whole range again (m/s).
const CREEP_RANGE_FRACTION: f64 = 0.35;
const FULL_RANGE_CLOSING_MPS: f64 = 1.0;

/// The reach of a standing obstacle's repulsion for a drone closing on it at `closing_mps`.
/// A full-range push at any speed makes a gap narrower than twice the range impassable (both
/// walls push back at its mouth) and throws a drone inside it from wall to wall; a drone that
/// creeps is stopped close in, one that rushes from as far as before. A walking obstacle closes
/// by itself and keeps the whole range.
fn reach(range_m: f64, o: &Moving, closing_mps: f64) -> f64 {
    if o.is_moving() {
        return range_m;
    }
    let share = (closing_mps / FULL_RANGE_CLOSING_MPS).clamp(0.0, 1.0);
    range_m * (CREEP_RANGE_FRACTION + (1.0 - CREEP_RANGE_FRACTION) * share)
}

/// How obstacles push a drone away (m/s²): along the swept volume's normal, once the gap left
/// after reacting and braking is below `range_m`, growing as 1/gap close in so that contact always
/// loses. The closing speed is relative: an obstacle walking into a hovering drone closes too.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Repulsion {
    pub gain_mps2: f64,
    pub range_m: f64,
    /// Where the bump starts falling (fraction of the range).
    pub bump_start: f64,
    pub max_accel_mps2: f64,
    pub body_radius_m: f64,
    /// Time from seeing a gap close to acting on it (s): a control period and the attitude lag.
    pub reaction_s: f64,
}

impl Repulsion {
    /// The repulsion of `cfg`'s obstacle gains for a drone of `body_radius_m` that takes
    /// `reaction_s` from sensing to acting. Hunters and the target use the same law.
    pub fn new(cfg: &AvoidanceCfg, body_radius_m: f64, reaction_s: f64) -> Self {
        Self {
            gain_mps2: cfg.obstacle_gain,
            range_m: cfg.obstacle_range_m,
            bump_start: OBSTACLE_BUMP_START,
            max_accel_mps2: cfg.max_accel_mps2,
            body_radius_m,
            reaction_s,
        }
    }

    pub fn accel(&self, position: Vec3, velocity: Vec3, obstacles: &[Moving]) -> Vec3 {
        let mut total = Vec3::zeros();
        for o in obstacles {
            if self.out_of_reach(&position, &velocity, o) {
                continue;
            }
            if let Some(push) = self.push_from(position, velocity, o) {
                total += push;
            }
        }
        total
    }

    /// What `o` adds to [`Self::accel`], if anything.
    fn push_from(&self, position: Vec3, velocity: Vec3, o: &Moving) -> Option<Vec3> {
        let range = self.range_m.max(1e-6);
        let relative = velocity - o.velocity;
        // Braking is planned at half the avoidance budget: the attitude lag eats into the
        // rest, and the repulsion ramps up over the range rather than jumping to its cap.
        let decel = 0.5 * self.max_accel_mps2.max(1e-6);
        // Look ahead as long as it takes to stop relative to the obstacle.
        let horizon = self.reaction_s + relative.norm() / decel;
        let (centre_gap, normal) = o.swept_clearance(&position, horizon);
        let closing = (-relative.dot(&normal)).max(0.0);
        let braking = closing * self.reaction_s + closing * closing / (2.0 * decel);
        let gap = (centre_gap - self.body_radius_m - braking).max(0.0);
        let range = reach(range, o, closing);
        let rho = bump(gap / range, self.bump_start);
        (rho > 0.0).then(|| {
            let closeness = (range / gap.max(0.1 * range)).min(4.0);
            // Damped along the normal, both ways: without it a drone in a narrow gap is
            // thrown from one wall to the other and gains speed each time.
            let along = relative.dot(&normal);
            normal * (self.gain_mps2 * rho * closeness - DAMPING_PER_S * rho * along)
        })
    }
}

impl Repulsion {
    /// Is `o` a sphere so far from `position` that [`Self::accel`] adds nothing for it, whatever
    /// the sweep's nearest copy and the closing speed: its centre less the whole sweep, the
    /// radii and the most braking the relative speed allows leave at least the full range, and
    /// the bump is 0 from there on. A drone's neighbours are spheres, most of them far off;
    /// this spares each its sweep. Widened by far more than rounding; false on NaN.
    fn out_of_reach(&self, position: &Vec3, velocity: &Vec3, o: &Moving) -> bool {
        let Solid::Sphere { center, radius_m } = o.solid else {
            return false;
        };
        let relative = (velocity - o.velocity).norm();
        let decel = 0.5 * self.max_accel_mps2.max(1e-6);
        let horizon = (self.reaction_s + relative / decel).max(0.0);
        // Braking is convex in the closing speed (0 to `relative`): its most is at an end.
        let braking = (relative * self.reaction_s + relative * relative / (2.0 * decel)).max(0.0);
        let least_gap = (position - center).norm()
            - o.velocity.norm() * horizon
            - radius_m
            - self.body_radius_m
            - braking;
        least_gap > self.range_m.max(1e-6) * (1.0 + 1e-9) + 1e-6
    }
}

/// Bump function of the paper's eqs 17–18: 1 below `bet`, a cosine fall to 0 at 1, 0 beyond.
pub fn bump(z: f64, bet: f64) -> f64 {
    if z < 0.0 {
        0.0
    } else if z < bet {
        1.0
    } else if z <= 1.0 {
        0.5 * (1.0 + (std::f64::consts::PI * (z - bet) / (1.0 - bet)).cos())
    } else {
        0.0
    }
}

/// `accel` without the part that pushes into a nearby obstacle: near a surface (within
/// `range_m` of the body) a drone tracking a goal beyond it slides along it instead.
pub fn slide_along(
    accel: Vec3,
    position: Vec3,
    velocity: Vec3,
    obstacles: &[Moving],
    body_radius_m: f64,
    range_m: f64,
) -> Vec3 {
    let mut a = accel;
    for o in obstacles {
        let (gap, normal) = o.solid.clearance(&position);
        let closing = (-(velocity - o.velocity).dot(&normal)).max(0.0);
        let range = reach(range_m, o, closing).max(1e-6);
        let w = bump((gap - body_radius_m).max(0.0) / range, 0.3);
        let into = a.dot(&normal);
        if w > 0.0 && into < 0.0 {
            a -= normal * (into * w);
        }
    }
    a
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A sphere [`Repulsion::out_of_reach`] leaves out would have pushed with nothing.
    #[test]
    fn what_is_out_of_reach_pushes_with_nothing() {
        use rand::{RngExt, SeedableRng};
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(7);
        let cfg = AvoidanceCfg::default();
        let (mut left_out, mut near) = (0, 0);
        for k in 0..20_000 {
            let r = Repulsion::new(&cfg, 0.15, [0.0, 0.15, 0.4][k % 3]);
            let mut v = || {
                Vec3::new(
                    rng.random_range(-3.0..3.0),
                    rng.random_range(-3.0..3.0),
                    rng.random_range(-3.0..3.0),
                )
            };
            let (position, velocity, center, drift) = (v() * 2.0, v(), v() * 2.0, v() * 0.5);
            let o = Moving::new(
                Solid::Sphere {
                    center,
                    radius_m: 0.15,
                },
                drift,
            );
            if r.out_of_reach(&position, &velocity, &o) {
                left_out += 1;
                assert_eq!(r.push_from(position, velocity, &o), None, "case {k}");
            } else if r.push_from(position, velocity, &o).is_some() {
                near += 1;
            }
        }
        assert!(
            left_out > 1000 && near > 200,
            "{left_out} left out, {near} pushing"
        );
    }

    /// A neighbour within the cylinder's half-height of the goal casts a column from the
    /// ground to `half_height` above it; one farther above or below casts none.
    #[test]
    fn a_neighbours_wake_is_a_column_to_half_height_above_it() {
        let goal = Vec3::new(0.0, 0.0, 5.0);
        let near = Vec3::new(1.0, 2.0, 7.0);
        let (far_above, far_below) = (Vec3::new(0.0, 0.0, 8.5), Vec3::new(0.0, 0.0, 1.5));
        let columns: Vec<Moving> =
            neighbour_wakes(goal, [near, far_above, far_below], 0.9, 3.5).collect();
        assert_eq!(columns.len(), 1);
        assert_eq!(
            columns[0].solid,
            Solid::Cylinder {
                center: Vec3::new(1.0, 2.0, 0.0),
                radius_m: 0.9,
                height_m: 10.5,
            }
        );
        assert_eq!(columns[0].velocity, Vec3::zeros());
    }

    fn walking_cylinder() -> Moving {
        Moving::new(
            Solid::Cylinder {
                center: Vec3::zeros(),
                radius_m: 0.5,
                height_m: 10.0,
            },
            Vec3::new(1.0, 0.0, 0.0),
        )
    }

    #[test]
    fn the_swept_volume_reaches_ahead_and_pushes_sideways() {
        let o = walking_cylinder();
        // 1.5 m ahead of the axis: clear now, inside the volume swept in 2 s.
        let p = Vec3::new(1.5, 0.2, 5.0);
        assert!(o.solid.clearance(&p).0 > 0.9);
        let (gap, normal) = o.swept_clearance(&p, 2.0);
        assert!(gap < 0.0, "{gap}");
        assert!(
            normal.y > 0.99,
            "sideways, to the side it is on: {normal:?}"
        );
        // Behind it nothing changes.
        let q = Vec3::new(-2.0, 0.0, 5.0);
        assert_eq!(o.swept_clearance(&q, 2.0), o.solid.clearance(&q));
    }

    /// A cylinder walking north at 0.5 m/s through a row of vertices at x = −0.5 … 0.5: the
    /// hunter beside it on the west holds a point on the west all the way through, and the
    /// point moves continuously; from the east, the mirror image. (Pushed along the normal
    /// alone, the point would jump 2.2 m from west to east as the vertex crosses the path.)
    #[test]
    fn a_vertex_an_obstacle_walks_through_is_held_on_the_hunters_side() {
        let f = Flyable::new(&Bounds::default(), 0.25, 1.0);
        let o = Moving::new(
            Solid::Cylinder {
                center: Vec3::zeros(),
                radius_m: 0.5,
                height_m: 10.0,
            },
            Vec3::new(0.0, 0.5, 0.0),
        );
        let (clearance, horizon) = (0.6, 2.0);
        for (side, holder) in [
            (-1.0, Vec3::new(-1.2, 0.5, 5.0)),
            (1.0, Vec3::new(1.2, 0.5, 5.0)),
        ] {
            let mut last: Option<Vec3> = None;
            for k in 0..=20 {
                let v = Vec3::new(-0.5 + 0.05 * k as f64, 0.5, 5.0);
                let g = safe_goal(v, holder, &f, &[o], clearance, horizon);
                assert!(
                    g.x * side > 1.0,
                    "vertex {v:?} held at {g:?}, not on side {side}"
                );
                let (gap, _) = o.swept_clearance(&g, horizon);
                assert!(gap >= clearance - 1e-9, "{g:?} only {gap} clear");
                if let Some(p) = last {
                    assert!((g - p).norm() < 0.06, "jumped from {p:?} to {g:?}");
                }
                last = Some(g);
            }
        }
        // A drone nowhere near the obstacle gets the nearest holdable point, as before.
        let v = Vec3::new(0.3, 0.5, 5.0);
        let far_west = Vec3::new(-5.0, 0.5, 5.0);
        let g = safe_goal(v, far_west, &f, &[o], clearance, horizon);
        assert!(
            (g.x - 1.1).abs() < 1e-9 && (g.y - 0.5).abs() < 1e-9,
            "{g:?}"
        );
    }

    #[test]
    fn mirroring_keeps_the_distance_from_the_path() {
        let o = walking_cylinder();
        let holder = Vec3::new(0.5, -1.5, 4.0);
        let p = Vec3::new(0.7, 0.4, 6.0);
        let q = o.toward_side_of(p, &holder, 2.0);
        assert!((q - Vec3::new(0.7, -0.4, 6.0)).norm() < 1e-12, "{q:?}");
        assert_eq!(o.swept_clearance(&q, 2.0).0, o.swept_clearance(&p, 2.0).0);
        // Already on the holder's side, or with the holder on the path: unchanged.
        assert_eq!(o.toward_side_of(q, &holder, 2.0), q);
        assert_eq!(o.toward_side_of(p, &Vec3::new(3.0, 0.0, 1.0), 2.0), p);
        // A standing sphere: mirrored across the plane through its centre facing the holder.
        let s = Moving::new(
            Solid::Sphere {
                center: Vec3::new(1.0, 1.0, 1.0),
                radius_m: 0.5,
            },
            Vec3::zeros(),
        );
        let q = s.toward_side_of(Vec3::new(1.0, 1.0, 1.3), &Vec3::new(1.0, 1.0, -2.0), 2.0);
        assert!((q - Vec3::new(1.0, 1.0, 0.7)).norm() < 1e-12, "{q:?}");
        // With no horizon a walking obstacle has no path yet: mirrored across the plane through
        // its centre facing the holder, as a standing one.
        let q = o.toward_side_of(Vec3::new(0.3, 0.4, 6.0), &Vec3::new(-2.0, 0.0, 4.0), 0.0);
        assert!((q - Vec3::new(-0.3, 0.4, 6.0)).norm() < 1e-12, "{q:?}");
    }

    fn ball(x: f64, y: f64) -> Moving {
        Moving::new(
            Solid::Sphere {
                center: Vec3::new(x, y, 5.0),
                radius_m: 0.5,
            },
            Vec3::zeros(),
        )
    }

    /// Pushed out of one obstacle into another that was already checked, the point goes round
    /// again until it is clear of both.
    #[test]
    fn a_goal_pushed_into_a_second_obstacle_is_pushed_out_of_it_too() {
        let f = Flyable::new(&Bounds::default(), 0.25, 1.0);
        let (b, a) = (ball(1.0, 0.6), ball(0.0, 0.0));
        let g = safe_goal(
            Vec3::new(0.1, 0.0, 5.0),
            Vec3::new(3.0, -3.0, 5.0),
            &f,
            &[b, a],
            0.3,
            2.0,
        );
        for o in [a, b] {
            let gap = o.swept_clearance(&g, 2.0).0;
            assert!(gap >= 0.3 - 1e-6, "{g:?} only {gap} clear of {o:?}");
        }
    }

    /// Where the clearance cannot be had (two balls 0.3 m apart, 0.3 m wanted from each), the
    /// passes bounce between them: the answer is the roomiest point they found, outside both
    /// (today on one's surface: the passes along the axis between them do not find the middle).
    #[test]
    fn in_a_gap_too_narrow_the_roomiest_point_is_kept() {
        let f = Flyable::new(&Bounds::default(), 0.25, 1.0);
        let obstacles = [ball(0.0, 0.0), ball(1.3, 0.0)];
        let g = safe_goal(
            Vec3::new(0.05, 0.0, 5.0),
            Vec3::new(0.65, 3.0, 5.0),
            &f,
            &obstacles,
            0.3,
            2.0,
        );
        let worst = obstacles
            .iter()
            .map(|o| o.swept_clearance(&g, 2.0).0)
            .fold(f64::INFINITY, f64::min);
        assert!(worst >= -1e-9, "{g:?} is inside an obstacle ({worst})");
    }

    #[test]
    fn goals_stay_in_the_box_and_out_of_the_way() {
        let bounds = Bounds::default();
        let f = Flyable::new(&bounds, 0.25, 1.0);
        let g = safe_goal(Vec3::new(0.0, 0.0, -1.0), Vec3::zeros(), &f, &[], 0.6, 2.0);
        assert_eq!(g, Vec3::new(0.0, 0.0, 1.0));
        let g = safe_goal(Vec3::new(12.0, 0.0, 5.0), Vec3::zeros(), &f, &[], 0.6, 2.0);
        assert!((g.x - 9.75).abs() < 1e-12);
        let o = walking_cylinder();
        let g = safe_goal(
            Vec3::new(1.0, 0.1, 5.0),
            Vec3::new(1.0, 3.0, 5.0),
            &f,
            &[o],
            0.6,
            2.0,
        );
        let (gap, _) = o.swept_clearance(&g, 2.0);
        assert!(gap >= 0.6 - 1e-9 && g.y > 1.0, "{g:?}");
    }

    #[test]
    fn a_walking_obstacle_repels_a_hovering_drone_before_a_standing_one_would() {
        let r = Repulsion {
            gain_mps2: 3.0,
            range_m: 0.5,
            bump_start: 0.3,
            max_accel_mps2: 4.0,
            body_radius_m: 0.25,
            reaction_s: 0.3,
        };
        let p = Vec3::new(1.9, 0.0, 5.0);
        let standing = Moving::new(walking_cylinder().solid, Vec3::zeros());
        assert_eq!(r.accel(p, Vec3::zeros(), &[standing]), Vec3::zeros());
        let a = r.accel(p, Vec3::zeros(), &[walking_cylinder()]);
        assert!(a.x > 0.5, "{a:?}");
    }

    #[test]
    fn sliding_removes_only_the_push_into_the_surface() {
        let o = Moving::new(walking_cylinder().solid, Vec3::zeros());
        let p = Vec3::new(0.9, 0.0, 5.0);
        // Closing at full speed: the whole range, and the push into the surface is gone.
        let closing = Vec3::new(-FULL_RANGE_CLOSING_MPS, 0.0, 0.0);
        let a = slide_along(Vec3::new(-2.0, 1.0, 0.0), p, closing, &[o], 0.25, 0.5);
        assert!(a.x.abs() < 1e-9 && (a.y - 1.0).abs() < 1e-12, "{a:?}");
        let away = slide_along(Vec3::new(2.0, 1.0, 0.0), p, closing, &[o], 0.25, 0.5);
        assert_eq!(away, Vec3::new(2.0, 1.0, 0.0));
    }

    /// Two standing cylinders (r 0.4 m) 1.2 m apart at the surfaces, a drone (r 0.25 m) at the
    /// mouth of the gap between them, flying in along its axis.
    fn gap_mouth(speed_mps: f64) -> (Vec3, Vec3, [Moving; 2]) {
        let post = |y: f64| {
            Moving::new(
                Solid::Cylinder {
                    center: Vec3::new(0.0, y, 0.0),
                    radius_m: 0.4,
                    height_m: 10.0,
                },
                Vec3::zeros(),
            )
        };
        (
            Vec3::new(-0.3, 0.0, 5.0),
            Vec3::new(speed_mps, 0.0, 0.0),
            [post(1.0), post(-1.0)],
        )
    }

    fn default_repulsion() -> Repulsion {
        Repulsion::new(&AvoidanceCfg::default(), 0.25, 0.2)
    }

    #[test]
    fn a_drone_that_creeps_into_a_narrow_gap_is_not_pushed_back() {
        let (p, v, posts) = gap_mouth(0.3);
        let a = default_repulsion().accel(p, v, &posts);
        assert!(a.x > -0.2 && a.y.abs() < 1e-9, "{a:?}");
        let tracking = slide_along(
            Vec3::new(1.0, 0.0, 0.0),
            p,
            v,
            &posts,
            0.25,
            AvoidanceCfg::default().obstacle_range_m,
        );
        assert!(tracking.x > 0.8, "{tracking:?}");
    }

    #[test]
    fn a_drone_that_rushes_at_a_standing_obstacle_is_pushed_from_the_whole_range() {
        let (_, _, [post, _]) = gap_mouth(0.0);
        // 0.5 m between body and surface, closing at 1.5 m/s.
        let p = Vec3::new(0.0, 1.0 - 0.4 - 0.25 - 0.5, 5.0);
        let a = default_repulsion().accel(p, Vec3::new(0.0, 1.5, 0.0), &[post]);
        assert!(a.y < -1.0, "{a:?}");
        assert_eq!(
            default_repulsion().accel(p, Vec3::zeros(), &[post]),
            Vec3::zeros(),
            "hovering there, it is left alone"
        );
    }
}
