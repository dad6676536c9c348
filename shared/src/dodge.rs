//! Dodging walking obstacles: when the motion a drone means to fly would touch an obstacle that
//! walks within the next seconds, it flies instead the velocity that keeps it clearest of
//! everything over those seconds, chosen from a fixed fan of candidates: the one nearest to what
//! it meant to fly among those that keep a margin.
//!
//! Beyond the paper, whose planner treats obstacles as standing still in each step. Repulsions
//! summed over obstacles cancel when two or three walking cylinders close on a drone from
//! different sides: it dithers in the middle until one of them hits it (the `clutter-move08`
//! failures). Their swept volumes do not help either: in such a squeeze the union of the paths
//! covers every way out. Predicting where each obstacle *will be* at each moment, against where
//! the drone will be if it flies a candidate velocity, finds the way out that opens behind a
//! passing cylinder. Pure and deterministic: a fixed candidate order, no randomness.

use crate::clutter::{Flyable, Moving};
use crate::geometry::Vec3;

/// A drone near this one, flown at constant velocity over the horizon.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Drone {
    pub position: Vec3,
    pub velocity: Vec3,
}

/// What a dodge keeps clear of.
#[derive(Debug, Clone, Copy)]
pub struct Surroundings<'a> {
    pub obstacles: &'a [Moving],
    pub drones: &'a [Drone],
    /// Whether the walls, floor and ceiling count.
    pub walls: bool,
}

/// The dodge of one drone.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Dodge {
    /// How far ahead candidates are judged (s).
    pub horizon_s: f64,
    pub body_radius_m: f64,
    /// The clearance beyond the body that a dodge keeps (m). It starts when the motion meant
    /// would touch a walking obstacle within the horizon and ends when that motion keeps this
    /// margin again.
    pub margin_m: f64,
    /// From deciding to the attitude starting to follow: a control period and the attitude lag (s).
    pub reaction_s: f64,
    /// The acceleration a dodge may use (m/s²).
    pub max_accel_mps2: f64,
    /// The fastest candidate (m/s).
    pub max_speed_mps: f64,
    /// Another drone's wake, as (radius, depth below it) (m): candidates that spend time in one
    /// are dearer.
    pub wake: Option<(f64, f64)>,
    /// The real walls, floor and ceiling less the body radius (not the formation's ground margin:
    /// a dodge may dip below it, not into the ground).
    pub walls: Flyable,
}

/// The fastest candidate of the fan, per `max_speed_mps` (the climbing ones are a little faster).
const FAN_SPEED_BOUND: f64 = 1.05;
/// Time between predicted samples (s).
const SAMPLE_S: f64 = 0.1;
/// How fast the dodge acceleration closes a velocity error (1/s): `1 / RESPONSE_S`.
const RESPONSE_S: f64 = 0.3;
/// Cost of a metre of clearance below the margin, in m/s of departure from the motion meant.
const CLEARANCE_WEIGHT: f64 = 20.0;
/// Cost of a second spent in another drone's wake, in m/s of departure.
const WAKE_WEIGHT: f64 = 1.5;
/// Cost of changing the dodge from one tick to the next, per m/s: damps switching between two
/// equally good ways out.
const CONTINUITY_WEIGHT: f64 = 0.3;

impl Dodge {
    /// The velocity to fly instead of `meant`, or `None` when `meant` keeps clear of every walking
    /// obstacle. `previous` is the last tick's dodge: while dodging, the release needs a wider
    /// margin than the start.
    pub fn choose(
        &self,
        position: Vec3,
        velocity: Vec3,
        meant: Vec3,
        previous: Option<Vec3>,
        around: &Surroundings,
    ) -> Option<Vec3> {
        let (obstacles, drones) = self.threatened(position, velocity, meant, previous, around)?;
        let around = &Surroundings {
            obstacles: &obstacles,
            drones: &drones,
            walls: around.walls,
        };
        // The cost of `w`, or `None` once it is certain not to be below `best` (with one): its
        // last two terms are known before the path is judged, and the judged ones only grow
        // along it (the clearance only falls, the wake time only adds up), so any partial sum,
        // rounded as the whole is, is no more than the whole. What is left out could never be
        // chosen.
        let cost = |w: Vec3, best: Option<f64>| {
            let away = (w - meant).norm();
            let turn = previous.map_or(0.0, |p| CONTINUITY_WEIGHT * (w - p).norm());
            let total = |j: &Judged| {
                CLEARANCE_WEIGHT * (self.margin_m - j.clearance).max(0.0)
                    + WAKE_WEIGHT * j.wake_s
                    + away
                    + turn
            };
            let beaten = |c: f64| best.is_some_and(|b| c >= b);
            if beaten(away + turn) {
                return None;
            }
            let j = self.judge_within(position, velocity, w, around, |j| beaten(total(j)))?;
            Some(total(&j))
        };
        // `meant` is judged to the end (it never gives up without a bound): the first best.
        let mut best = (cost(meant, None).unwrap_or(f64::INFINITY), meant);
        for w in previous.into_iter().chain(self.fan()) {
            if let Some(c) = cost(w, Some(best.0))
                && c < best.0
            {
                best = (c, w);
            }
        }
        Some(best.1)
    }

    /// Whether `meant` needs a dodge: `None` if not, else what is within reach of any candidate
    /// (the obstacles, the drones) for the search.
    fn threatened(
        &self,
        position: Vec3,
        velocity: Vec3,
        meant: Vec3,
        previous: Option<Vec3>,
        around: &Surroundings,
    ) -> Option<(Vec<Moving>, Vec<Drone>)> {
        let fastest = [velocity, meant, previous.unwrap_or_default()]
            .iter()
            .map(|v| v.norm())
            .fold(FAN_SPEED_BOUND * self.max_speed_mps, f64::max);
        let (obstacles, drones) = self.within_reach(position, fastest, around);
        let walking: Vec<Moving> = obstacles
            .iter()
            .filter(|o| o.is_moving())
            .copied()
            .collect();
        if walking.is_empty() {
            return None;
        }
        // Only walking obstacles start a dodge: the walls, the standing obstacles and the
        // other drones are the planner's and the repulsion's (and a meant motion run on for the
        // whole horizon would cross a wall it is only approaching).
        let threat = Surroundings {
            obstacles: &walking,
            drones: &[],
            walls: false,
        };
        // Start at a predicted contact, stop once the margin is back: a dodge is for what the
        // repulsion cannot handle, and a drone that dodged every near pass would never hold
        // its vertex (goals keep only `planner.margin_m` from a walking obstacle's sweep).
        let needed = if previous.is_some() {
            self.margin_m
        } else {
            0.0
        };
        if self.judge(position, velocity, meant, &threat).clearance >= needed {
            return None;
        }
        Some((obstacles, drones))
    }

    /// What can come within the margin (or, for drones, put the drone in a wake) in the horizon,
    /// for paths no faster than `fastest`: clearance changes no faster than the two speeds added,
    /// so what is left out could not change any candidate's cost.
    fn within_reach(
        &self,
        position: Vec3,
        fastest: f64,
        around: &Surroundings,
    ) -> (Vec<Moving>, Vec<Drone>) {
        let h = self.horizon_s;
        let obstacles = around
            .obstacles
            .iter()
            .filter(|o| {
                let gap = o.solid.clearance(&position).0 - self.body_radius_m;
                gap - (fastest + o.velocity.norm()) * h < self.margin_m
            })
            .copied()
            .collect();
        let felt = self.wake.map_or(0.0, |(r, depth)| r.hypot(depth));
        let reach = felt.max(2.0 * self.body_radius_m + self.margin_m);
        let drones = around
            .drones
            .iter()
            .filter(|d| (d.position - position).norm() - (fastest + d.velocity.norm()) * h < reach)
            .copied()
            .collect();
        (obstacles, drones)
    }

    /// The acceleration that turns `velocity` into the dodge `w`.
    pub fn accel(&self, velocity: Vec3, w: Vec3) -> Vec3 {
        let a = (w - velocity) / RESPONSE_S;
        let n = a.norm();
        if n > self.max_accel_mps2 {
            a * (self.max_accel_mps2 / n)
        } else {
            a
        }
    }

    /// The candidates, in a fixed order: hovering, 16 headings × 3 speeds × climb, level and
    /// descent, and straight up and down.
    fn fan(&self) -> impl Iterator<Item = Vec3> + '_ {
        const HEADINGS: usize = 16;
        let speeds = [0.3, 0.6, 1.0].map(|f| f * self.max_speed_mps);
        let climbs = [0.0, 0.3, -0.3].map(|f| f * self.max_speed_mps);
        let level = (0..HEADINGS).flat_map(move |h| {
            let (sin, cos) = (std::f64::consts::TAU * h as f64 / HEADINGS as f64).sin_cos();
            speeds.into_iter().flat_map(move |s| {
                climbs
                    .into_iter()
                    .map(move |c| Vec3::new(s * cos, s * sin, c))
            })
        });
        let vertical = [0.3, 0.6, -0.3, -0.6].map(|f| Vec3::new(0.0, 0.0, f * self.max_speed_mps));
        std::iter::once(Vec3::zeros()).chain(level).chain(vertical)
    }

    /// Where the drone will be `t` s from now if it sets out to fly `w` from `velocity`: the old
    /// velocity through the reaction time, then a first-order approach to `w` that is slower
    /// when the change needs more than the acceleration budget.
    fn predict(&self, position: Vec3, velocity: Vec3, w: Vec3, t: f64) -> Vec3 {
        let r = self.reaction_s.min(t);
        let after = t - r;
        let tau = RESPONSE_S.max((w - velocity).norm() / (2.0 * self.max_accel_mps2.max(1e-6)));
        position + velocity * r + w * after + (velocity - w) * (tau * (1.0 - (-after / tau).exp()))
    }

    /// The least clearance over the horizon of the path that flies `w`, and the time it spends
    /// in other drones' wakes.
    fn judge(&self, position: Vec3, velocity: Vec3, w: Vec3, around: &Surroundings) -> Judged {
        match self.judge_within(position, velocity, w, around, |_| false) {
            Some(j) => j,
            None => unreachable!("a judge that never gives up"),
        }
    }

    /// [`Dodge::judge`], given up (`None`) as soon as `give_up` says so of what is judged so
    /// far: the least clearance of the samples up to now, their wake time.
    fn judge_within(
        &self,
        position: Vec3,
        velocity: Vec3,
        w: Vec3,
        around: &Surroundings,
        give_up: impl Fn(&Judged) -> bool,
    ) -> Option<Judged> {
        let samples = (self.horizon_s / SAMPLE_S).ceil().max(1.0) as usize;
        // A drone that is already near a wall (or still on the ground) is not blamed for it:
        // the walls are moved out so that where it is now keeps the margin, and only coming
        // closer to them costs.
        let walls_slack = (self.margin_m - self.wall_clearance(position)).max(0.0);
        let mut judged = Judged {
            clearance: f64::INFINITY,
            wake_s: 0.0,
        };
        for k in 1..=samples {
            let t = k as f64 * SAMPLE_S;
            let x = self.predict(position, velocity, w, t);
            let mut c = if around.walls {
                self.wall_clearance(x) + walls_slack
            } else {
                f64::INFINITY
            };
            for o in around.obstacles {
                c = c.min(o.at(t).clearance(&x).0 - self.body_radius_m);
            }
            for d in around.drones {
                let q = d.position + d.velocity * t;
                c = c.min((x - q).norm() - 2.0 * self.body_radius_m);
                if let Some((radius, depth)) = self.wake {
                    let dz = q.z - x.z;
                    let dxy = ((x.x - q.x).powi(2) + (x.y - q.y).powi(2)).sqrt();
                    if dxy < radius && dz > 0.0 && dz < depth {
                        judged.wake_s += SAMPLE_S;
                    }
                }
            }
            judged.clearance = judged.clearance.min(c);
            if give_up(&judged) {
                return None;
            }
        }
        Some(judged)
    }

    fn wall_clearance(&self, x: Vec3) -> f64 {
        let below = x - self.walls.min;
        let above = self.walls.max - x;
        below.min().min(above.min())
    }
}

#[derive(Debug, Clone, Copy)]
struct Judged {
    clearance: f64,
    wake_s: f64,
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::geometry::Solid;
    use crate::scenario::Bounds;

    fn dodge() -> Dodge {
        let bounds = Bounds {
            min: [-10.0, -10.0, 0.0],
            max: [10.0, 10.0, 12.0],
        };
        Dodge {
            horizon_s: 2.0,
            body_radius_m: 0.25,
            margin_m: 0.25,
            reaction_s: 0.2,
            max_accel_mps2: 4.0,
            max_speed_mps: 2.5,
            wake: Some((1.5, 3.5)),
            walls: Flyable::new(&bounds, 0.25, 0.0),
        }
    }

    fn cylinder(x: f64, y: f64, vx: f64, vy: f64) -> Moving {
        Moving::new(
            Solid::Cylinder {
                center: Vec3::new(x, y, 0.0),
                radius_m: 0.5,
                height_m: 10.0,
            },
            Vec3::new(vx, vy, 0.0),
        )
    }

    fn among(obstacles: &[Moving]) -> Surroundings<'_> {
        Surroundings {
            obstacles,
            drones: &[],
            walls: true,
        }
    }

    fn least_clearance(d: &Dodge, w: Vec3, obstacles: &[Moving]) -> f64 {
        let around = among(obstacles);
        d.judge(Vec3::new(0.0, 0.0, 5.0), Vec3::zeros(), w, &around)
            .clearance
    }

    #[test]
    fn nothing_walking_nothing_to_dodge() {
        let d = dodge();
        let standing = [cylinder(1.0, 0.0, 0.0, 0.0)];
        let around = among(&standing);
        let p = Vec3::new(0.0, 0.0, 5.0);
        assert_eq!(
            d.choose(p, Vec3::zeros(), Vec3::zeros(), None, &around),
            None
        );
    }

    #[test]
    fn a_cylinder_walking_past_at_a_distance_is_left_alone() {
        let d = dodge();
        let passing = [cylinder(-5.0, 3.0, 0.8, 0.0)];
        let around = among(&passing);
        let p = Vec3::new(0.0, 0.0, 5.0);
        assert_eq!(
            d.choose(p, Vec3::zeros(), Vec3::zeros(), None, &around),
            None
        );
    }

    #[test]
    fn a_squeeze_from_three_sides_is_left_by_the_side_that_opens() {
        // Three cylinders close on a hovering drone from the left, above and below; the way out
        // is to the right, behind none of them.
        let d = dodge();
        let squeeze = [
            cylinder(-1.6, 0.0, 0.8, 0.0),
            cylinder(0.3, 1.8, 0.0, -0.8),
            cylinder(0.3, -1.8, 0.0, 0.8),
        ];
        let around = among(&squeeze);
        let p = Vec3::new(0.0, 0.0, 5.0);
        let staying = least_clearance(&d, Vec3::zeros(), &squeeze);
        assert!(staying < 0.0, "staying put is hit: {staying}");
        let w = d
            .choose(p, Vec3::zeros(), Vec3::zeros(), None, &around)
            .expect("a squeeze is dodged");
        // The margin is soft (a metre short of it costs as much as 20 m/s of detour), so a tight
        // way out may shave it a little; it never comes near contact.
        let leaving = least_clearance(&d, w, &squeeze);
        assert!(w.x > 0.0, "the dodge {w:?} is not to the open side");
        assert!(
            leaving >= 0.75 * d.margin_m,
            "the dodge {w:?} keeps only {leaving} m"
        );
    }

    #[test]
    fn a_dodge_is_the_safe_candidate_nearest_to_what_was_meant() {
        // One cylinder walks at the drone from the front while it means to fly straight at it:
        // of every candidate that keeps the margin, the dodge is the one nearest to that.
        let d = dodge();
        let oncoming = [cylinder(2.0, 0.0, -0.8, 0.0)];
        let around = among(&oncoming);
        let p = Vec3::new(0.0, 0.0, 5.0);
        let meant = Vec3::new(0.75, 0.0, 0.0);
        let w = d
            .choose(p, Vec3::zeros(), meant, None, &around)
            .expect("flying at it is hit");
        assert!(least_clearance(&d, w, &oncoming) >= d.margin_m);
        let nearest_safe = d
            .fan()
            .filter(|c| least_clearance(&d, *c, &oncoming) >= d.margin_m)
            .map(|c| (c - meant).norm())
            .fold(f64::INFINITY, f64::min);
        assert!(
            ((w - meant).norm() - nearest_safe).abs() < 1e-9,
            "{w:?} is {} m/s from the meant motion, the nearest safe one {nearest_safe}",
            (w - meant).norm()
        );
    }

    #[test]
    fn the_last_dodge_is_kept_when_it_is_as_good() {
        // A cylinder walks straight at a hovering drone: left and right are equally good ways
        // out, and a drone that dodged right last tick goes on dodging right.
        let d = dodge();
        let oncoming = [cylinder(2.0, 0.0, -0.8, 0.0)];
        let around = among(&oncoming);
        let p = Vec3::new(0.0, 0.0, 5.0);
        for side in [1.0, -1.0] {
            let last = Vec3::new(0.0, side * 0.6 * d.max_speed_mps, 0.0);
            let w = d
                .choose(p, Vec3::zeros(), Vec3::zeros(), Some(last), &around)
                .expect("hovering is hit");
            assert!(w.y * side > 0.0, "dodged {w:?} after {last:?}");
        }
    }

    #[test]
    fn a_dodge_keeps_out_of_a_neighbours_wake() {
        // One way out passes under a neighbour hovering 2 m up (on the side the fan tries
        // first): the dodge takes the other, where nothing is above.
        let d = dodge();
        let oncoming = [cylinder(2.0, 0.0, -0.8, 0.0)];
        let above_one_side = [Drone {
            position: Vec3::new(0.0, 1.2, 7.0),
            velocity: Vec3::zeros(),
        }];
        let around = Surroundings {
            obstacles: &oncoming,
            drones: &above_one_side,
            walls: true,
        };
        let p = Vec3::new(0.0, 0.0, 5.0);
        let w = d
            .choose(p, Vec3::zeros(), Vec3::zeros(), None, &around)
            .expect("hovering is hit");
        assert!(w.y < 0.0, "dodged {w:?}, under the neighbour");
    }

    #[test]
    fn a_dodge_keeps_out_of_the_ground() {
        // A cylinder walks at a drone 0.5 m above the floor: diving is no way out.
        let d = dodge();
        let oncoming = [cylinder(2.0, 0.0, -0.8, 0.0)];
        let around = among(&oncoming);
        let p = Vec3::new(0.0, 0.0, 0.5);
        let w = d
            .choose(p, Vec3::zeros(), Vec3::new(0.0, 0.0, -1.0), None, &around)
            .expect("the dive is hit");
        for k in 1..=20 {
            let x = d.predict(p, Vec3::zeros(), w, k as f64 * 0.1);
            assert!(x.z >= d.walls.min.z - 1e-9, "{w:?} reaches z {}", x.z);
        }
    }

    #[test]
    fn climbing_toward_the_ceiling_is_not_a_dodge() {
        // A drone 1.2 m under the ceiling climbs toward a goal just below it, and a cylinder
        // walks by 1.5 m away: run on for the whole horizon, the climb would cross the ceiling,
        // but the ceiling is the planner's; nothing walks into the drone.
        let d = dodge();
        let passing = [cylinder(1.5, 2.0, 0.0, -0.3)];
        let around = among(&passing);
        let p = Vec3::new(0.0, 0.0, 10.5);
        let climb = Vec3::new(0.0, 0.0, 1.2);
        assert_eq!(d.choose(p, climb, climb, None, &around), None);
    }

    #[test]
    fn the_dodge_accel_is_capped() {
        let d = dodge();
        let a = d.accel(Vec3::zeros(), Vec3::new(10.0, 0.0, 0.0));
        assert!((a.norm() - d.max_accel_mps2).abs() < 1e-9);
        let a = d.accel(Vec3::zeros(), Vec3::new(0.3, 0.0, 0.0));
        assert!((a.x - 1.0).abs() < 1e-9);
    }

    /// `choose` as it was before candidates could be given up on: every candidate judged to
    /// the end, the cheapest kept (the first of equals).
    fn choose_exhaustively(
        d: &Dodge,
        position: Vec3,
        velocity: Vec3,
        meant: Vec3,
        previous: Option<Vec3>,
        around: &Surroundings,
    ) -> Option<Vec3> {
        let (obstacles, drones) = d.threatened(position, velocity, meant, previous, around)?;
        let around = &Surroundings {
            obstacles: &obstacles,
            drones: &drones,
            walls: around.walls,
        };
        let cost = |w: Vec3| {
            let j = d.judge(position, velocity, w, around);
            CLEARANCE_WEIGHT * (d.margin_m - j.clearance).max(0.0)
                + WAKE_WEIGHT * j.wake_s
                + (w - meant).norm()
                + previous.map_or(0.0, |p| CONTINUITY_WEIGHT * (w - p).norm())
        };
        let mut best = (cost(meant), meant);
        for w in previous.into_iter().chain(d.fan()) {
            let c = cost(w);
            if c < best.0 {
                best = (c, w);
            }
        }
        Some(best.1)
    }

    fn vec3(range: f64) -> impl proptest::strategy::Strategy<Value = Vec3> {
        use proptest::prelude::*;
        (-range..range, -range..range, -range..range).prop_map(|(x, y, z)| Vec3::new(x, y, z))
    }

    proptest::proptest! {
        #![proptest_config(proptest::prelude::ProptestConfig::with_cases(400))]
        /// Giving candidates up once they cannot win picks what judging all of them picks.
        #[test]
        fn the_pruned_search_picks_what_the_full_one_picks(
            walkers in proptest::collection::vec((vec3(3.0), vec3(1.0)), 1..5),
            drones in proptest::collection::vec((vec3(3.0), vec3(1.0)), 0..4),
            velocity in vec3(2.0),
            meant in vec3(2.0),
            previous in proptest::option::of(vec3(2.0)),
        ) {
            let d = dodge();
            let position = Vec3::new(0.0, 0.0, 5.0);
            let obstacles: Vec<Moving> = walkers
                .iter()
                .map(|(p, v)| cylinder(p.x, p.y, v.x, v.y))
                .collect();
            let drones: Vec<Drone> = drones
                .iter()
                .map(|(p, v)| Drone { position: position + p, velocity: *v })
                .collect();
            let around = Surroundings { obstacles: &obstacles, drones: &drones, walls: true };
            let want = choose_exhaustively(&d, position, velocity, meant, previous, &around);
            let got = d.choose(position, velocity, meant, previous, &around);
            proptest::prop_assert_eq!(got.map(|v| v.map(f64::to_bits)), want.map(|v| v.map(f64::to_bits)));
        }
    }
}
