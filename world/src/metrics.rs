//! The run's metrics (SPEC §10), accumulated by the world from ground truth.

use serde::{Deserialize, Serialize};
use swarmhunt_shared::geometry::{Vec3, inside_convex_hull};

/// Per-UAV downwash figures.
#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
pub struct UavDownwash {
    pub agent: String,
    pub max_mps2: f64,
    pub exposure_s: f64,
}

#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
pub struct DownwashSummary {
    /// Time during which at least one hunter felt more than the tolerance (s).
    pub exposure_s: f64,
    pub tolerance_mps2: f64,
    pub max_mps2: f64,
    pub per_uav: Vec<UavDownwash>,
}

/// Collisions by who hit what. A hunter's collision ends its flight; the target's are counted
/// apart, because a target that crashes is a failed scenario, not a hunter's fault.
#[derive(Debug, Clone, Copy, Default, Serialize, Deserialize, PartialEq, Eq)]
pub struct CollisionCounts {
    pub hunter_hunter: u64,
    pub hunter_target: u64,
    pub hunter_obstacle: u64,
    pub hunter_ground: u64,
    pub target_obstacle: u64,
    pub target_ground: u64,
    /// A walking obstacle ran into a hunter's drone that was already down (landed, or on the
    /// ground with its process dead): reported, but no collision of the team that flies, and so
    /// not a failure. Written only when there is one (older records have none).
    #[serde(default, skip_serializing_if = "is_zero")]
    pub downed_obstacle: u64,
}

fn is_zero(n: &u64) -> bool {
    *n == 0
}

/// What a collision was between, for [`CollisionCounts::record`].
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum CollisionKind {
    /// Two drones; `with_target` when one of them is the target.
    Uav {
        with_target: bool,
    },
    Obstacle {
        target: bool,
    },
    /// An obstacle into a hunter's drone that was down already.
    DownedObstacle,
    Ground {
        target: bool,
    },
}

impl CollisionCounts {
    pub fn record(&mut self, kind: CollisionKind) {
        let slot = match kind {
            CollisionKind::Uav { with_target: false } => &mut self.hunter_hunter,
            CollisionKind::Uav { with_target: true } => &mut self.hunter_target,
            CollisionKind::Obstacle { target: false } => &mut self.hunter_obstacle,
            CollisionKind::Obstacle { target: true } => &mut self.target_obstacle,
            CollisionKind::DownedObstacle => &mut self.downed_obstacle,
            CollisionKind::Ground { target: false } => &mut self.hunter_ground,
            CollisionKind::Ground { target: true } => &mut self.target_ground,
        };
        *slot += 1;
    }

    /// Collisions that a hunter took part in (a hunter–target contact counts: a hunter crashed).
    pub fn hunter(&self) -> u64 {
        self.hunter_hunter + self.hunter_target + self.hunter_obstacle + self.hunter_ground
    }

    /// The target's own crashes, into an obstacle or the ground.
    pub fn target(&self) -> u64 {
        self.target_obstacle + self.target_ground
    }

    /// The collisions of drones that fly: a downed drone struck is not one.
    pub fn total(&self) -> u64 {
        self.hunter() + self.target()
    }
}

impl std::ops::AddAssign for CollisionCounts {
    fn add_assign(&mut self, o: Self) {
        self.hunter_hunter += o.hunter_hunter;
        self.hunter_target += o.hunter_target;
        self.hunter_obstacle += o.hunter_obstacle;
        self.hunter_ground += o.hunter_ground;
        self.target_obstacle += o.target_obstacle;
        self.target_ground += o.target_ground;
        self.downed_obstacle += o.downed_obstacle;
    }
}

#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
pub struct EncirclementError {
    pub mean: f64,
    pub max: f64,
}

#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
pub struct PathLength {
    pub total: f64,
    pub per_hunter: Vec<f64>,
}

/// The physical outcome of a run, as summary.json reports it.
#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
pub struct MetricsSummary {
    pub captured: bool,
    pub capture_time_s: Option<f64>,
    pub encirclement_error_m: Option<EncirclementError>,
    pub path_length_m: PathLength,
    pub min_separation_m: f64,
    pub min_obstacle_clearance_m: Option<f64>,
    /// All collisions, the target's included; `collisions_by_kind` splits them.
    pub collisions: u64,
    pub collisions_by_kind: CollisionCounts,
    pub downwash: DownwashSummary,
    pub sim_time_s: f64,
}

/// Accumulates the metrics tick by tick.
#[derive(Debug, Clone)]
pub struct Metrics {
    names: Vec<String>,
    hunters: usize,
    tolerance: f64,
    capture_tolerance: f64,
    hold_s: f64,
    pub collisions: CollisionCounts,
    min_separation: f64,
    min_clearance: Option<f64>,
    path: Vec<f64>,
    last_position: Vec<Option<Vec3>>,
    max_downwash: Vec<f64>,
    /// Exposure in whole nanoseconds of physics steps, turned into seconds once, at the end: a
    /// sum of 250 steps of 0.002 s in `f64` is 0.5000000000000003 s, which the batch's "at most
    /// 0.5 s" would fail.
    exposure_ns: Vec<u64>,
    exposure_any_ns: u64,
    /// Start of the current unbroken encirclement, if any.
    encircled_since: Option<f64>,
    /// The encirclement has held for `hold_s` and not broken since.
    encircled: bool,
    capture_time: Option<f64>,
    error_sum: f64,
    error_max: f64,
    error_count: u64,
    sim_time: f64,
}

/// A change of the encirclement, for the event log.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Encirclement {
    /// The first capture; the encirclement began at `since`.
    Captured {
        since: f64,
    },
    /// Encircled again after losing it (after a fault, say).
    Recaptured {
        since: f64,
    },
    Lost,
}

/// One tick's view of the encirclement: each live hunter's position and vertex.
#[derive(Debug, Clone, Copy)]
pub struct Slot {
    pub position: Vec3,
    pub vertex: Vec3,
}

/// A physics step's length in whole nanoseconds (within half a nanosecond of it).
fn seconds_to_ns(dt: f64) -> u64 {
    if dt.is_finite() && dt > 0.0 {
        (dt * 1e9).round() as u64
    } else {
        0
    }
}

/// Whole nanoseconds in seconds, correctly rounded: 500,000,000 ns are 0.5 s exactly.
fn ns_to_seconds(ns: u64) -> f64 {
    ns as f64 / 1e9
}

impl Metrics {
    pub fn new(
        names: Vec<String>,
        hunters: usize,
        tolerance: f64,
        capture_tolerance: f64,
        hold_s: f64,
    ) -> Self {
        let n = names.len();
        Self {
            names,
            hunters,
            tolerance,
            capture_tolerance,
            hold_s,
            collisions: CollisionCounts::default(),
            min_separation: f64::INFINITY,
            min_clearance: None,
            path: vec![0.0; hunters],
            last_position: vec![None; hunters],
            max_downwash: vec![0.0; n],
            exposure_ns: vec![0; n],
            exposure_any_ns: 0,
            encircled_since: None,
            encircled: false,
            capture_time: None,
            error_sum: 0.0,
            error_max: 0.0,
            error_count: 0,
            sim_time: 0.0,
        }
    }

    /// One physics step of downwash: `downwash[i]` is UAV i's acceleration (m/s², ≤ 0).
    pub fn record_downwash(&mut self, downwash: &[f64], dt: f64) {
        let mut any = false;
        let step_ns = seconds_to_ns(dt);
        for (i, a) in downwash.iter().enumerate() {
            let a = a.abs();
            self.max_downwash[i] = self.max_downwash[i].max(a);
            if a > self.tolerance {
                self.exposure_ns[i] = self.exposure_ns[i].saturating_add(step_ns);
                any |= i < self.hunters;
            }
        }
        if any {
            self.exposure_any_ns = self.exposure_any_ns.saturating_add(step_ns);
        }
    }

    pub fn record_separation(&mut self, d: f64) {
        self.min_separation = self.min_separation.min(d);
    }

    pub fn record_clearance(&mut self, d: f64) {
        self.min_clearance = Some(self.min_clearance.map_or(d, |m| m.min(d)));
    }

    pub fn record_positions(&mut self, hunters: &[Vec3]) {
        for (i, p) in hunters.iter().enumerate() {
            if let Some(last) = self.last_position[i] {
                self.path[i] += (p - last).norm();
            }
            self.last_position[i] = Some(*p);
        }
    }

    /// Capture check at time `t`: every live hunter within tolerance of its vertex and, for four
    /// or more, the target inside their convex hull; held for `hold_s`.
    pub fn record_encirclement(
        &mut self,
        t: f64,
        target: &Vec3,
        slots: &[Slot],
    ) -> Option<Encirclement> {
        self.sim_time = t;
        let was = self.encircled;
        if slots.is_empty() {
            self.encircled_since = None;
            self.encircled = false;
            return was.then_some(Encirclement::Lost);
        }
        let on_vertices = slots
            .iter()
            .all(|s| (s.position - s.vertex).norm() <= self.capture_tolerance);
        // The hull only when it can matter: the answer is `on_vertices && surrounded` either way.
        let surrounded = on_vertices
            && (slots.len() < 4 || {
                let points: Vec<Vec3> = slots.iter().map(|s| s.position).collect();
                inside_convex_hull(target, &points)
            });
        let mut change = None;
        if on_vertices && surrounded {
            let since = *self.encircled_since.get_or_insert(t);
            if !self.encircled && t - since >= self.hold_s - 1e-9 {
                self.encircled = true;
                change = Some(if self.capture_time.is_none() {
                    self.capture_time = Some(since);
                    Encirclement::Captured { since }
                } else {
                    Encirclement::Recaptured { since }
                });
            }
        } else {
            self.encircled_since = None;
            if self.encircled {
                self.encircled = false;
                change = Some(Encirclement::Lost);
            }
        }
        if self.capture_time.is_some() {
            for s in slots {
                let e = (s.position - s.vertex).norm();
                self.error_sum += e;
                self.error_max = self.error_max.max(e);
                self.error_count += 1;
            }
        }
        change
    }

    pub fn captured(&self) -> bool {
        self.capture_time.is_some()
    }

    pub fn summary(&self) -> MetricsSummary {
        MetricsSummary {
            captured: self.capture_time.is_some(),
            capture_time_s: self.capture_time,
            encirclement_error_m: (self.error_count > 0).then(|| EncirclementError {
                mean: self.error_sum / self.error_count as f64,
                max: self.error_max,
            }),
            path_length_m: PathLength {
                total: self.path.iter().sum(),
                per_hunter: self.path.clone(),
            },
            min_separation_m: if self.min_separation.is_finite() {
                self.min_separation
            } else {
                0.0
            },
            min_obstacle_clearance_m: self.min_clearance,
            collisions: self.collisions.total(),
            collisions_by_kind: self.collisions,
            downwash: DownwashSummary {
                exposure_s: ns_to_seconds(self.exposure_any_ns),
                tolerance_mps2: self.tolerance,
                max_mps2: self.max_downwash.iter().copied().fold(0.0, f64::max),
                per_uav: self
                    .names
                    .iter()
                    .enumerate()
                    .map(|(i, n)| UavDownwash {
                        agent: n.clone(),
                        max_mps2: self.max_downwash[i],
                        exposure_s: ns_to_seconds(self.exposure_ns[i]),
                    })
                    .collect(),
            },
            sim_time_s: self.sim_time,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn capture_needs_the_hold_time() {
        let mut m = Metrics::new(vec!["a".into()], 1, 1.0, 0.5, 1.0);
        let slot = [Slot {
            position: Vec3::zeros(),
            vertex: Vec3::new(0.1, 0.0, 0.0),
        }];
        for k in 0..10 {
            m.record_encirclement(k as f64 * 0.1, &Vec3::zeros(), &slot);
        }
        assert!(!m.captured());
        m.record_encirclement(1.0, &Vec3::zeros(), &slot);
        assert_eq!(m.summary().capture_time_s, Some(0.0));
    }

    /// 250 physics steps of 2 ms in a wake are 0.5 s of exposure, not the 0.5000000000000003 s
    /// that adding up 0.002 gives (and that failed the batch's "at most 0.5 s"); a step below
    /// the tolerance, or felt only by the target, adds nothing to the hunters' figure.
    #[test]
    fn exposure_is_whole_steps_of_time() {
        let mut m = Metrics::new(vec!["hunter-0".into(), "target".into()], 1, 1.0, 0.5, 1.0);
        for _ in 0..250 {
            m.record_downwash(&[-1.5, 0.0], 0.002);
        }
        m.record_downwash(&[-0.5, -3.0], 0.002);
        let d = m.summary().downwash;
        assert_eq!(d.exposure_s, 0.5);
        assert_eq!(d.per_uav[0].exposure_s, 0.5);
        assert_eq!(d.per_uav[1].exposure_s, 0.002);
        assert_eq!(d.max_mps2, 3.0);
    }
}
