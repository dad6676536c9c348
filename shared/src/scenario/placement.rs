//! `[random_obstacles]` made concrete: obstacles at seeded random spots, clear of the starts,
//! of the target's path and of each other.

use rand::RngExt;
use rand_chacha::ChaCha8Rng;

use super::{
    Behaviour, CircleSpec, CylinderSpec, MAX_OBSTACLES, ObstacleKind, ObstacleSpec,
    RandomObstacles, Scenario, ScenarioError, SphereSpec, Spread, WaypointsSpec,
};
use crate::seeding;

/// Places `spec`'s obstacles into `s.obstacles`, drawing from the scenario's obstacle stream.
pub(super) fn place_random_obstacles(
    s: &mut Scenario,
    spec: &RandomObstacles,
    file: &str,
) -> Result<(), ScenarioError> {
    check(spec, file)?;
    let most = spec.count.bounds()[1];
    if most > MAX_OBSTACLES.saturating_sub(s.obstacles.len()) {
        return Err(ScenarioError::new(
            file,
            key("count"),
            format!(
                "at most {MAX_OBSTACLES} obstacles in all (obstacles has {}), got up to {most}",
                s.obstacles.len()
            ),
        ));
    }
    let mut rng = seeding::stream(s.seed, seeding::Stream::Obstacles);
    let count = spec.count.draw(&mut rng);
    let placer = Placer {
        spec,
        file,
        lo: s.bounds.min,
        hi: s.bounds.max,
        keep_clear: keep_clear(s),
    };
    let mut placed = 0;
    for _attempt in 0..10_000 {
        if placed == count {
            break;
        }
        if let Some(o) = placer.attempt(&mut rng, &s.obstacles)? {
            s.obstacles.push(o);
            placed += 1;
        }
    }
    if placed < count {
        return Err(ScenarioError::new(
            file,
            key("count"),
            format!(
                "only {placed} of {count} obstacles fit inside the bounds (bounds.min = {:?}, \
                 bounds.max = {:?}) with random_obstacles.radius_m up to {} m, 1 m apart and \
                 random_obstacles.clearance_m = {} m from the starts and the target's path",
                s.bounds.min,
                s.bounds.max,
                spec.radius_m.bounds()[1],
                spec.clearance_m
            ),
        ));
    }
    Ok(())
}

fn key(k: &str) -> String {
    format!("random_obstacles.{k}")
}

/// The ranges of `spec`: every `[lo, hi]` ordered, sizes positive, speed and clearance not
/// negative.
fn check(spec: &RandomObstacles, file: &str) -> Result<(), ScenarioError> {
    let [c_lo, c_hi] = spec.count.bounds();
    if c_lo > c_hi {
        return Err(ScenarioError::new(
            file,
            key("count"),
            "range [lo, hi] needs lo <= hi",
        ));
    }
    for (name, spread, min) in [
        ("radius_m", spec.radius_m, f64::MIN_POSITIVE),
        ("height_m", spec.height_m, f64::MIN_POSITIVE),
        ("speed_mps", spec.speed_mps, 0.0),
        ("clearance_m", Spread::Fixed(spec.clearance_m), 0.0),
    ] {
        let [lo, hi] = spread.bounds();
        if !(lo >= min && hi >= lo) {
            let reason = match (spread, min > 0.0) {
                (Spread::Range(_), _) => format!(
                    "range [lo, hi] needs {} lo <= hi, got [{lo}, {hi}]",
                    if min > 0.0 { "0 <" } else { "0 <=" }
                ),
                (Spread::Fixed(_), true) => "must be > 0".to_string(),
                (Spread::Fixed(_), false) => "must be >= 0".to_string(),
            };
            return Err(ScenarioError::new(file, key(name), reason));
        }
        // The resolved file keeps sizes to the micrometre: a smaller one would become 0.
        if min > 0.0 && lo < 1e-6 {
            return Err(ScenarioError::new(
                file,
                key(name),
                format!(
                    "must be at least 1e-6 m (sizes are resolved to the micrometre), got {lo:?}"
                ),
            ));
        }
    }
    Ok(())
}

/// The xy points obstacles keep `clearance_m` from: every start, and the target's path.
fn keep_clear(s: &Scenario) -> Vec<[f64; 2]> {
    let mut keep_clear: Vec<[f64; 2]> =
        s.hunters.iter().map(|h| [h.start[0], h.start[1]]).collect();
    keep_clear.push([s.target.start[0], s.target.start[1]]);
    match &s.target.behaviour {
        Behaviour::Waypoints(WaypointsSpec { points, .. }) => {
            keep_clear.extend(points.iter().map(|p| [p[0], p[1]]));
        }
        // The circle itself is the target's path: keep obstacles off it at the start.
        Behaviour::Circle(CircleSpec {
            center, radius_m, ..
        }) => keep_clear.extend((0..12).map(|k| {
            let a = k as f64 * std::f64::consts::TAU / 12.0;
            [
                center[0] + radius_m * a.cos(),
                center[1] + radius_m * a.sin(),
            ]
        })),
        Behaviour::Hover | Behaviour::Evade(_) => {}
    }
    keep_clear
}

/// One obstacle at a time, drawn inside the bounds `lo..hi`.
struct Placer<'a> {
    spec: &'a RandomObstacles,
    file: &'a str,
    lo: [f64; 3],
    hi: [f64; 3],
    keep_clear: Vec<[f64; 2]>,
}

impl Placer<'_> {
    /// Draws one obstacle; `None` if it lands too close to a kept-clear point or to one of
    /// `placed`.
    fn attempt(
        &self,
        rng: &mut ChaCha8Rng,
        placed: &[ObstacleSpec],
    ) -> Result<Option<ObstacleSpec>, ScenarioError> {
        let (spec, lo, hi) = (self.spec, self.lo, self.hi);
        // Fixed values draw nothing, so files without ranges keep their old layouts.
        let radius = spec.radius_m.draw(rng);
        let height = spec.height_m.draw(rng);
        let speed = spec.speed_mps.draw(rng);
        let kind = match spec.kind {
            ObstacleKind::Mixed if rng.random_bool(0.5) => ObstacleKind::Sphere,
            ObstacleKind::Mixed => ObstacleKind::Cylinder,
            k => k,
        };
        let pad = radius + 0.5;
        let x = self.uniform(rng, lo[0] + pad, hi[0] - pad)?;
        let y = self.uniform(rng, lo[1] + pad, hi[1] - pad)?;
        let z_top = match kind {
            ObstacleKind::Sphere => hi[2],
            _ => height,
        };
        let z = self.uniform(rng, lo[2] + pad, z_top - pad)?;
        let heading = rng.random_range(0.0..std::f64::consts::TAU);
        let clear = radius + spec.clearance_m;
        let too_close = self
            .keep_clear
            .iter()
            .any(|c| (c[0] - x).hypot(c[1] - y) < clear)
            || placed.iter().any(|o| {
                let (c, r) = match o {
                    ObstacleSpec::Cylinder(CylinderSpec {
                        center, radius_m, ..
                    }) => (*center, *radius_m),
                    ObstacleSpec::Sphere(SphereSpec {
                        center, radius_m, ..
                    }) => ([center[0], center[1]], *radius_m),
                };
                (c[0] - x).hypot(c[1] - y) < r + radius + 1.0
            });
        if too_close {
            return Ok(None);
        }
        let velocity = [speed * heading.cos(), speed * heading.sin(), 0.0];
        let round = |v: f64| (v * 1e6).round() / 1e6;
        Ok(Some(match kind {
            ObstacleKind::Sphere => ObstacleSpec::Sphere(SphereSpec {
                center: [round(x), round(y), round(z)],
                radius_m: round(radius),
                velocity: velocity.map(round),
            }),
            _ => ObstacleSpec::Cylinder(CylinderSpec {
                center: [round(x), round(y)],
                radius_m: round(radius),
                height_m: round(height),
                velocity: velocity.map(round),
            }),
        }))
    }

    /// A uniform draw in `a..b` (an empty range widened to 1 nm). `random_range` panics on an
    /// empty or non-finite range (huge bounds or radius): say so instead.
    fn uniform(&self, rng: &mut ChaCha8Rng, a: f64, b: f64) -> Result<f64, ScenarioError> {
        let (lo, hi) = (self.lo, self.hi);
        let b = b.max(a + 1e-9);
        if !(b - a).is_finite() {
            Err(ScenarioError::new(
                self.file,
                "bounds",
                format!("too large to place random_obstacles in: {lo:?}..{hi:?}"),
            ))
        } else if a < b {
            Ok(rng.random_range(a..b))
        } else {
            let max_radius = self.spec.radius_m.bounds()[1];
            Err(ScenarioError::new(
                self.file,
                key("radius_m"),
                format!(
                    "obstacles of radius {max_radius:?} m do not fit inside the bounds {lo:?}..{hi:?}"
                ),
            ))
        }
    }
}
