//! Scenario families: what varies from seed to seed (`[randomise]`, and the ranges of
//! `[random_obstacles]`), drawn while a scenario is resolved, so one file describes a family and
//! the resolved `scenario.toml` of each seed replays that one member exactly.

use rand::RngExt;
use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};

use super::{Behaviour, Bounds, Scenario, ScenarioError};

/// A number, or a range `[lo, hi]` drawn uniformly once per use (per obstacle, per seed).
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
#[serde(untagged)]
pub enum Spread<T> {
    Fixed(T),
    Range([T; 2]),
}

impl<'de, T: serde::de::DeserializeOwned> Deserialize<'de> for Spread<T> {
    /// Hand-written rather than `untagged`: serde's untagged error ("did not match any variant")
    /// would not say what is expected.
    fn deserialize<D: serde::Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        use serde::de::Error;
        let value = toml::Value::deserialize(d)?;
        match value {
            toml::Value::Array(items) => {
                if items.len() != 2 {
                    return Err(D::Error::custom(format!(
                        "a range is [lo, hi], got {} numbers",
                        items.len()
                    )));
                }
                let mut it = items.into_iter();
                let mut next = || -> Result<T, D::Error> {
                    it.next()
                        .unwrap_or(toml::Value::Integer(0))
                        .try_into()
                        .map_err(|e: toml::de::Error| {
                            D::Error::custom(format!("in range: {}", e.message()))
                        })
                };
                Ok(Spread::Range([next()?, next()?]))
            }
            other => other.try_into().map(Spread::Fixed).map_err(|e| {
                D::Error::custom(format!(
                    "expected a number or a range [lo, hi]: {}",
                    e.message()
                ))
            }),
        }
    }
}

impl<T> Spread<T>
where
    T: rand::distr::uniform::SampleUniform + PartialOrd + Copy,
{
    /// The value for one use: a range draws from `rng`, a fixed value draws nothing (so a file
    /// without ranges keeps the random stream it always had).
    pub fn draw(&self, rng: &mut ChaCha8Rng) -> T {
        match *self {
            Spread::Fixed(v) => v,
            Spread::Range([lo, hi]) if hi > lo => rng.random_range(lo..=hi),
            Spread::Range([lo, _]) => lo,
        }
    }

    /// `[lo, hi]` (equal for a fixed value).
    pub fn bounds(&self) -> [T; 2] {
        match *self {
            Spread::Fixed(v) => [v, v],
            Spread::Range(r) => r,
        }
    }
}

/// `[randomise]`: how the hunters and the target vary per seed. The obstacles vary through the
/// ranges of `[random_obstacles]`.
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Randomise {
    /// Each hunter's start moves by a uniform offset within a horizontal disc of this radius (m);
    /// its altitude stays (a hunter on the ground takes off from the ground).
    #[serde(default)]
    pub hunter_jitter_m: f64,
    /// Each hunter starts at a uniform random point of this box instead of its `start`
    /// (the starts keep 1 m apart).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub hunter_region: Option<Bounds>,
    /// The target's start, its circle centre and its waypoints all move by one common horizontal
    /// offset within a disc of this radius (m).
    #[serde(default)]
    pub target_jitter_m: f64,
    /// One of these behaviours is drawn per seed; empty: the target's own behaviour.
    #[serde(default)]
    pub target_behaviours: Vec<Behaviour>,
    /// The behaviour's speed is drawn from this range (m/s); hover has none.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub target_speed_mps: Option<[f64; 2]>,
}

/// Starts closer than this are redrawn (m): well clear of the two body radii validation needs.
const MIN_START_SPACING_M: f64 = 1.0;

impl Randomise {
    /// Checks the section's own numbers; each failure names the key.
    pub fn check(&self, file: &str) -> Result<(), ScenarioError> {
        let key = |k: &str| format!("randomise.{k}");
        if self.hunter_jitter_m < 0.0 {
            return Err(ScenarioError::new(
                file,
                key("hunter_jitter_m"),
                "must be >= 0",
            ));
        }
        if self.target_jitter_m < 0.0 {
            return Err(ScenarioError::new(
                file,
                key("target_jitter_m"),
                "must be >= 0",
            ));
        }
        if let Some([lo, hi]) = self.target_speed_mps
            && !(lo > 0.0 && hi >= lo)
        {
            return Err(ScenarioError::new(
                file,
                key("target_speed_mps"),
                format!("must be a range [lo, hi] with 0 < lo <= hi, got [{lo}, {hi}]"),
            ));
        }
        if let Some(r) = &self.hunter_region
            && (0..3).any(|a| r.min[a] > r.max[a])
        {
            return Err(ScenarioError::new(
                file,
                key("hunter_region"),
                "min must not exceed max on any axis",
            ));
        }
        Ok(())
    }

    /// Applies the section to `s` (hunter starts, target start and behaviour), drawing from `rng`
    /// in a fixed order.
    pub fn apply(
        &self,
        s: &mut Scenario,
        rng: &mut ChaCha8Rng,
        file: &str,
    ) -> Result<(), ScenarioError> {
        self.check(file)?;
        self.check_candidates(s, file)?;
        let pad = s.vehicle.body_radius_m;
        let (lo, hi) = (s.bounds.min, s.bounds.max);
        let inside = |p: [f64; 3]| -> [f64; 3] {
            let mut q = p;
            for a in 0..3 {
                let (l, h) = (lo[a] + pad, hi[a] - pad);
                q[a] = if a == 2 {
                    // The ground is a valid start (take-off); the ceiling is not.
                    p[a].max(lo[a]).min(h.max(lo[a]))
                } else {
                    p[a].max(l).min(h.max(l))
                };
            }
            q
        };

        if !self.target_behaviours.is_empty() {
            let i = rng.random_range(0..self.target_behaviours.len());
            s.target.behaviour = self.target_behaviours[i].clone();
        }
        if let Some([a, b]) = self.target_speed_mps {
            let v = if b > a { rng.random_range(a..=b) } else { a };
            set_speed(&mut s.target.behaviour, v);
        }
        if self.target_jitter_m > 0.0 {
            let d = disc(rng, self.target_jitter_m);
            let shift = |p: [f64; 3]| inside([p[0] + d[0], p[1] + d[1], p[2]]);
            s.target.start = shift(s.target.start);
            match &mut s.target.behaviour {
                Behaviour::Circle(c) => c.center = shift(c.center),
                Behaviour::Waypoints(w) => {
                    for p in &mut w.points {
                        *p = shift(*p);
                    }
                }
                Behaviour::Hover | Behaviour::Evade(_) => {}
            }
        }
        if self.hunter_jitter_m > 0.0 || self.hunter_region.is_some() {
            self.place_hunters(s, rng, &inside);
        }
        Ok(())
    }

    /// Each target behaviour as it can be drawn (with the drawn speed), so that a bad one is
    /// named as itself rather than as `target.behaviour` of the seeds that happen to draw it.
    fn check_candidates(&self, s: &Scenario, file: &str) -> Result<(), ScenarioError> {
        for (i, b) in self.target_behaviours.iter().enumerate() {
            let mut b = b.clone();
            if let Some([lo, _]) = self.target_speed_mps {
                set_speed(&mut b, lo);
            }
            super::validate::behaviour(s, &b, &format!("randomise.target_behaviours[{i}]"), file)?;
        }
        Ok(())
    }

    /// New hunter starts, jittered or drawn in the region, each at least `MIN_START_SPACING_M`
    /// from those before it and the target (200 draws, then the last one drawn).
    fn place_hunters(
        &self,
        s: &mut Scenario,
        rng: &mut ChaCha8Rng,
        inside: &dyn Fn([f64; 3]) -> [f64; 3],
    ) {
        let originals: Vec<[f64; 3]> = s.hunters.iter().map(|h| h.start).collect();
        let target = s.target.start;
        let mut placed: Vec<[f64; 3]> = Vec::with_capacity(originals.len());
        for original in &originals {
            let mut candidate = *original;
            for _attempt in 0..200 {
                candidate = match &self.hunter_region {
                    Some(r) => inside([
                        uniform(rng, r.min[0], r.max[0]),
                        uniform(rng, r.min[1], r.max[1]),
                        uniform(rng, r.min[2], r.max[2]),
                    ]),
                    None => {
                        let d = disc(rng, self.hunter_jitter_m);
                        inside([original[0] + d[0], original[1] + d[1], original[2]])
                    }
                };
                let spaced = placed
                    .iter()
                    .chain(std::iter::once(&target))
                    .all(|p| dist(p, &candidate) >= MIN_START_SPACING_M);
                if spaced {
                    break;
                }
            }
            placed.push(candidate);
        }
        for (h, p) in s.hunters.iter_mut().zip(placed) {
            h.start = p;
        }
    }
}

impl Randomise {
    /// `e`, a rejection of the resolved scenario, saying which of this section's keys drew the
    /// value it rejects (a start, the target's behaviour) and for which seed: the file holds
    /// only the key that drew it, not the value.
    pub(super) fn blame(&self, mut e: ScenarioError, seed: u64) -> ScenarioError {
        let key = e.key.as_str();
        let mut by = Vec::new();
        if key.starts_with("hunters[") && key.ends_with(".start") {
            if self.hunter_region.is_some() {
                by.push("hunter_region");
            } else if self.hunter_jitter_m > 0.0 {
                by.push("hunter_jitter_m");
            }
        }
        if key.starts_with("target.") {
            let moved = key == "target.start"
                || key.starts_with("target.behaviour.center")
                || key.starts_with("target.behaviour.points");
            if moved && self.target_jitter_m > 0.0 {
                by.push("target_jitter_m");
            }
            if key.starts_with("target.behaviour") && !self.target_behaviours.is_empty() {
                by.push("target_behaviours");
            }
            if key == "target.behaviour.speed_mps" && self.target_speed_mps.is_some() {
                by.push("target_speed_mps");
            }
        }
        if !by.is_empty() {
            let by: Vec<String> = by.iter().map(|k| format!("randomise.{k}")).collect();
            e.reason = format!(
                "{} (as drawn by {} for seed {seed})",
                e.reason,
                by.join(" and ")
            );
        }
        e
    }
}

fn set_speed(b: &mut Behaviour, v: f64) {
    match b {
        Behaviour::Hover => {}
        Behaviour::Circle(c) => c.speed_mps = v,
        Behaviour::Waypoints(w) => w.speed_mps = v,
        Behaviour::Evade(e) => e.speed_mps = v,
    }
}

fn uniform(rng: &mut ChaCha8Rng, a: f64, b: f64) -> f64 {
    if b > a { rng.random_range(a..=b) } else { a }
}

/// A uniform point of the disc of radius `r` (m), as an xy offset.
fn disc(rng: &mut ChaCha8Rng, r: f64) -> [f64; 2] {
    let radius = r * rng.random_range(0.0f64..=1.0).sqrt();
    let angle = rng.random_range(0.0..std::f64::consts::TAU);
    [radius * angle.cos(), radius * angle.sin()]
}

fn dist(a: &[f64; 3], b: &[f64; 3]) -> f64 {
    ((a[0] - b[0]).powi(2) + (a[1] - b[1]).powi(2) + (a[2] - b[2]).powi(2)).sqrt()
}
