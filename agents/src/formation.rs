//! Formation vertices around the target (SPEC §6; paper §4, Fig. 11–12).
//!
//! N hunters take N points on a sphere of radius R around the target: the platonic solids for
//! N = 4, 6, 8, 12, 20, a horizontal single / pair / triangle for N = 1, 2, 3 and a spread
//! otherwise. The shape is then turned so that no vertex sits in another vertex's downwash
//! cylinder, nor in the target's (paper Fig. 12: the tetrahedron is tilted so that no vertex is
//! straight above the target).
//!
//! # Orientation
//!
//! The downwash test only looks at |Δxy| and |Δz|, and both are invariant under a yaw about the
//! world z axis. So an orientation is, for the test, nothing but the body direction `u` that is
//! turned onto world up. The search scores every `u` by the worst normalised separation
//! `s = max(|Δxy| / radius, |Δz| / half_height)` over all vertex pairs and all vertex–target
//! pairs (`s ≥ 1` ⇔ outside), scans a fixed Fibonacci grid of `u` on the upper hemisphere
//! (`u` and `−u` score the same), polishes the best few with a deterministic pattern search and
//! keeps the first best. The yaw is then fixed by putting vertex 0 at azimuth 0.
//!
//! For a fixed shape and orientation every separation scales linearly with the radius, so the
//! best orientation does not depend on R and the worst separation at R is `R · (worst at 1)`;
//! [`min_feasible_radius`] uses that.
//!
//! # Spreads
//!
//! The spread is the Fibonacci (golden-angle) spiral, oriented as above, whenever that clears
//! every cylinder. Otherwise it is the better of that and a downwash-aware layout of two rings
//! (an equatorial ring and a smaller one alternately above and below it; see `rings`): projected
//! on the ground that is two concentric rings, the way the disc packs best.
//!
//! # Feasibility with the hovering-wake cylinder (0.9 m × ±3.5 m, R = 2 m)
//!
//! (The coordinator uses the scenario's cylinder, 1.5 m by default, widened by the capture
//! tolerance, and grows the sphere to fit; see `coordinator.rs`.)
//!
//! A 2 m sphere spans at most 4 m in z, barely more than the 3.5 m half-height, so the condition
//! is in effect horizontal: every vertex at least 0.9 m from the target's axis and every pair at
//! least 0.9 m apart in xy. It holds for every N in 1…20 except 12 and 20: no rotation of the
//! icosahedron or the dodecahedron fits (worst separation 0.834 for both; they need
//! R ≥ 2.40 m, see [`min_feasible_radius`]; the coordinator may scale the radius up to that).
//! The Fibonacci spread fits for 5, 7, 9, 10, 11; 13…19 need the ring layout.

use swarmhunt_shared::geometry::Vec3;
use swarmhunt_shared::scenario::AvoidanceCfg;

/// The downwash cylinder two drones must keep out of: |Δxy| < radius_m and |Δz| < half_height_m
/// means "inside".
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Cylinder {
    pub radius_m: f64,
    pub half_height_m: f64,
}

impl From<&AvoidanceCfg> for Cylinder {
    /// The scenario's avoidance cylinder: `r_sens_m` wide, `h_sens_m` high each way.
    fn from(a: &AvoidanceCfg) -> Self {
        Self {
            radius_m: a.r_sens_m,
            half_height_m: a.h_sens_m,
        }
    }
}

impl Cylinder {
    /// The cylinder that bounds a hovering neighbour's jet wake (0.9 m × ±3.5 m): the reference
    /// the feasibility table above and the tests are laid out for. Runs use the scenario's.
    #[cfg(test)]
    pub(crate) const HOVERING_WAKE: Cylinder = Cylinder {
        radius_m: 0.9,
        half_height_m: 3.5,
    };

    /// This cylinder grown by `radius_m` sideways and by `half_height_m` up and down (m).
    pub fn grown(self, radius_m: f64, half_height_m: f64) -> Self {
        Self {
            radius_m: self.radius_m + radius_m,
            half_height_m: self.half_height_m + half_height_m,
        }
    }

    fn scaled(self, k: f64) -> Self {
        Self {
            radius_m: self.radius_m * k,
            half_height_m: self.half_height_m * k,
        }
    }
}

/// Name of the shape [`formation`] uses for `n` hunters (for logs and events).
pub fn shape_name(n: usize) -> &'static str {
    match n {
        1 => "single",
        2 => "pair",
        3 => "triangle",
        4 => "tetrahedron",
        6 => "octahedron",
        8 => "cube",
        12 => "icosahedron",
        20 => "dodecahedron",
        _ => "spread",
    }
}

/// `n` offsets from the target, each of length `radius_m`, oriented so that the worst normalised
/// separation (see [`worst_separation`]) is as large as the search finds.
///
/// Deterministic: the same inputs give bit-identical output. A radius that is not positive and
/// finite gives `n` zero offsets (there is no sphere to put them on).
pub fn formation(n: usize, radius_m: f64, cylinder: Cylinder) -> Vec<Vec3> {
    if n == 0 {
        return Vec::new();
    }
    if !(radius_m.is_finite() && radius_m > 0.0) {
        return vec![Vec3::zeros(); n];
    }
    // Work on the unit sphere against the cylinder seen at that scale.
    let unit_cylinder = cylinder.scaled(1.0 / radius_m);
    let unit = match n {
        // Horizontal shapes are already optimal: every xy distance is as large as it can be.
        1..=3 => horizontal_ring(n),
        4 | 6 | 8 | 12 | 20 => orient(&solid(n), unit_cylinder),
        _ => {
            let (fib, fib_worst) = fibonacci_oriented(n, unit_cylinder);
            // The uniform spread wins whenever it is clear of every cylinder; otherwise the
            // ring layout, if it separates better.
            match rings(n, unit_cylinder) {
                Some((ring, ring_worst)) if fib_worst < 1.0 && ring_worst > fib_worst => ring,
                _ => fib,
            }
        }
    };
    unit.into_iter().map(|p| p * radius_m).collect()
}

/// The worst normalised separation of a formation: the minimum over every vertex pair and every
/// vertex–target pair (the target at the origin) of `max(|Δxy| / radius_m, |Δz| / half_height_m)`.
/// At least 1 means nobody is inside anybody's cylinder. Infinite for an empty set or a cylinder
/// of zero size.
pub fn worst_separation(offsets: &[Vec3], cylinder: Cylinder) -> f64 {
    let mut worst = f64::INFINITY;
    for (i, a) in offsets.iter().enumerate() {
        worst = worst.min(separation(a, &Vec3::zeros(), cylinder));
        for b in &offsets[i + 1..] {
            worst = worst.min(separation(a, b, cylinder));
        }
    }
    worst
}

/// Normalised separation of two points against `cylinder`: ≥ 1 means outside each other's.
pub fn separation(a: &Vec3, b: &Vec3, cylinder: Cylinder) -> f64 {
    let d = a - b;
    ratio(d.x.hypot(d.y), cylinder.radius_m).max(ratio(d.z.abs(), cylinder.half_height_m))
}

/// The smallest formation radius at which [`formation`] keeps everybody outside everybody's
/// cylinder (worst separation ≥ 1). Exact for the orientation the search finds, because all
/// separations scale linearly with the radius; add a small margin before using it, since at
/// exactly this radius the worst pair sits on the cylinder's wall. 0 for `n = 0`.
pub fn min_feasible_radius(n: usize, cylinder: Cylinder) -> f64 {
    // At R = 1 the unit cylinder is `cylinder` itself; the worst separation at R is R times it.
    let worst = match n {
        0 => return 0.0,
        1..=3 => worst_separation(&horizontal_ring(n), cylinder),
        4 | 6 | 8 | 12 | 20 => worst_separation(&orient(&solid(n), cylinder), cylinder),
        _ => {
            let fib = fibonacci_oriented(n, cylinder).1;
            rings(n, cylinder).map_or(fib, |(_, ring)| ring.max(fib))
        }
    };
    if worst > 0.0 {
        1.0 / worst
    } else {
        f64::INFINITY
    }
}

fn ratio(d: f64, limit: f64) -> f64 {
    if limit > 0.0 {
        d / limit
    } else {
        f64::INFINITY
    }
}

/// Unit points in the xy plane: +x first, then counter-clockwise. The pair is exactly
/// (+1, 0, 0), (−1, 0, 0): callers rely on it.
fn horizontal_ring(n: usize) -> Vec<Vec3> {
    if n == 2 {
        return vec![Vec3::x(), -Vec3::x()];
    }
    (0..n)
        .map(|k| {
            let a = std::f64::consts::TAU * k as f64 / n as f64;
            Vec3::new(a.cos(), a.sin(), 0.0)
        })
        .collect()
}

/// Unit vertices of the platonic solid with `n` vertices (exact coordinates).
fn solid(n: usize) -> Vec<Vec3> {
    let phi = (1.0 + 5f64.sqrt()) / 2.0;
    let mut pts: Vec<Vec3> = match n {
        4 => vec![
            Vec3::new(1.0, 1.0, 1.0),
            Vec3::new(1.0, -1.0, -1.0),
            Vec3::new(-1.0, 1.0, -1.0),
            Vec3::new(-1.0, -1.0, 1.0),
        ],
        6 => vec![
            Vec3::x(),
            -Vec3::x(),
            Vec3::y(),
            -Vec3::y(),
            Vec3::z(),
            -Vec3::z(),
        ],
        8 => signs3().map(|[a, b, c]| Vec3::new(a, b, c)).collect(),
        // (0, ±1, ±φ) and its cyclic permutations.
        12 => signs2()
            .flat_map(|[a, b]| cyclic(0.0, a, b * phi))
            .collect(),
        // (±1, ±1, ±1) and the cyclic permutations of (0, ±1/φ, ±φ).
        20 => signs3()
            .map(|[a, b, c]| Vec3::new(a, b, c))
            .chain(signs2().flat_map(|[a, b]| cyclic(0.0, a / phi, b * phi)))
            .collect(),
        _ => Vec::new(),
    };
    for p in &mut pts {
        p.normalize_mut();
    }
    pts
}

fn signs2() -> impl Iterator<Item = [f64; 2]> {
    [[1.0, 1.0], [1.0, -1.0], [-1.0, 1.0], [-1.0, -1.0]].into_iter()
}

fn signs3() -> impl Iterator<Item = [f64; 3]> {
    signs2().flat_map(|[a, b]| [[a, b, 1.0], [a, b, -1.0]])
}

fn cyclic(a: f64, b: f64, c: f64) -> [Vec3; 3] {
    [Vec3::new(a, b, c), Vec3::new(b, c, a), Vec3::new(c, a, b)]
}

/// The Fibonacci spread, oriented, and its worst separation.
fn fibonacci_oriented(n: usize, unit_cylinder: Cylinder) -> (Vec<Vec3>, f64) {
    let fib = orient(&fibonacci_sphere(n), unit_cylinder);
    let worst = worst_separation(&fib, unit_cylinder);
    (fib, worst)
}

/// Steps of the ring layout search.
const RING_RADII: usize = 39;
const RING_OFFSETS: usize = 8;

/// The downwash-aware spread for N where the Fibonacci spread does not fit: `m` points on the
/// equator and `n − m` on a ring of radius ρ (in xy), alternately above and below it, turned by
/// an azimuth offset. Projected, that is two concentric rings, which is how the xy disc packs
/// best; the inner ring above and below keeps the target inside the hull. The best layout of a
/// fixed grid (first best kept) and its worst separation; `None` for n < 5.
fn rings(n: usize, unit_cylinder: Cylinder) -> Option<(Vec<Vec3>, f64)> {
    let mut best: Option<(Vec<Vec3>, f64)> = None;
    let mut best_worst = f64::NEG_INFINITY;
    let tau = std::f64::consts::TAU;
    let r = unit_cylinder.radius_m;
    let h = unit_cylinder.half_height_m;
    for m in n.div_ceil(2).max(3)..=n.saturating_sub(2) {
        let k = n - m;
        // Neighbours on the equator are this far apart: a bound no offset or ρ can beat.
        if ratio(2.0 * (std::f64::consts::PI / m as f64).sin(), r) <= best_worst {
            continue;
        }
        for ri in 0..RING_RADII {
            let rho = 0.2 + 0.02 * ri as f64;
            let z = (1.0 - rho * rho).sqrt();
            // The inner ring against the target: also an upper bound.
            if ratio(rho, r).max(ratio(z, h)) <= best_worst {
                continue;
            }
            for oi in 0..RING_OFFSETS {
                let offset = tau / m as f64 * oi as f64 / RING_OFFSETS as f64;
                let outer = (0..m).map(|j| {
                    let a = tau * j as f64 / m as f64;
                    Vec3::new(a.cos(), a.sin(), 0.0)
                });
                let inner = (0..k).map(|j| {
                    let a = offset + tau * j as f64 / k as f64;
                    let zj = if j % 2 == 0 { z } else { -z };
                    Vec3::new(rho * a.cos(), rho * a.sin(), zj)
                });
                let pts: Vec<Vec3> = outer.chain(inner).collect();
                let worst = worst_separation(&pts, unit_cylinder);
                if worst > best_worst {
                    best_worst = worst;
                    best = Some((pts, worst));
                }
            }
        }
    }
    best
}

/// The golden-angle spiral: near-uniform for any n, deterministic, unit length.
fn fibonacci_sphere(n: usize) -> Vec<Vec3> {
    (0..n)
        .map(|k| spiral_point(k, 1.0 - (2 * k + 1) as f64 / n as f64))
        .collect()
}

/// Point `k` of the golden-angle spiral, at height `z` (|z| ≤ 1) on the unit sphere: each point
/// turned by the golden angle from the one before, so evenly spaced heights give a near-uniform
/// spread.
fn spiral_point(k: usize, z: f64) -> Vec3 {
    let golden = std::f64::consts::PI * (3.0 - 5f64.sqrt());
    let rho = (1.0 - z * z).max(0.0).sqrt();
    let a = golden * k as f64;
    Vec3::new(rho * a.cos(), rho * a.sin(), z)
}

/// Directions in the grid scan (upper hemisphere), about 4° apart. With the polish below this
/// beats a 60 000-direction scan for every solid (see the tests), in about a millisecond for
/// N = 20.
const GRID: usize = 1200;
/// How many of the best grid directions the pattern search polishes.
const POLISH: usize = 6;
/// Accepted moves per step size before the polish halves the step anyway.
const MOVES_PER_STEP: usize = 4;

/// Turn the unit points so that the best body direction (for `cylinder`) points up, and yaw
/// them so that vertex 0 lies at azimuth 0.
fn orient(points: &[Vec3], cylinder: Cylinder) -> Vec<Vec3> {
    if !(cylinder.radius_m > 0.0 && cylinder.half_height_m > 0.0) {
        // Nothing can be inside a cylinder of zero size: any orientation is fine.
        return points.to_vec();
    }
    let scorer = Scorer::new(points, cylinder);
    let up = scorer.best_up();
    frame(points, up)
}

/// Express `points` in a right-handed frame whose z axis is `up` and whose x axis is vertex 0's
/// direction orthogonal to `up` (any perpendicular if vertex 0 is on the axis).
fn frame(points: &[Vec3], up: Vec3) -> Vec<Vec3> {
    let first = points.first().copied().unwrap_or_else(Vec3::x);
    let mut e1 = first - up * first.dot(&up);
    if e1.norm() < 1e-9 {
        let helper = if up.x.abs() < 0.9 {
            Vec3::x()
        } else {
            Vec3::y()
        };
        e1 = helper - up * helper.dot(&up);
    }
    e1.normalize_mut();
    let e2 = up.cross(&e1);
    points
        .iter()
        .map(|p| Vec3::new(p.dot(&e1), p.dot(&e2), p.dot(&up)))
        .collect()
}

/// Scores a candidate "up" direction by the squared worst normalised separation. The target is
/// just one more point (the origin), so the items are every vertex and every pair difference.
struct Scorer {
    /// (item, |item|²)
    items: Vec<(Vec3, f64)>,
    inv_r2: f64,
    inv_h2: f64,
}

impl Scorer {
    fn new(points: &[Vec3], cylinder: Cylinder) -> Self {
        let mut items = Vec::with_capacity(points.len() * (points.len() + 1) / 2);
        for (i, a) in points.iter().enumerate() {
            items.push((*a, a.norm_squared()));
            for b in &points[i + 1..] {
                let d = a - b;
                items.push((d, d.norm_squared()));
            }
        }
        Self {
            items,
            inv_r2: 1.0 / (cylinder.radius_m * cylinder.radius_m),
            inv_h2: 1.0 / (cylinder.half_height_m * cylinder.half_height_m),
        }
    }

    /// min over items of max(|Δxy|²/r², Δz²/h²) with Δz along `up` (unit).
    fn score(&self, up: &Vec3) -> f64 {
        let mut worst = f64::INFINITY;
        for (d, d2) in &self.items {
            let dz2 = d.dot(up).powi(2);
            let s = ((d2 - dz2).max(0.0) * self.inv_r2).max(dz2 * self.inv_h2);
            if s < worst {
                worst = s;
            }
        }
        worst
    }

    fn best_up(&self) -> Vec3 {
        // Top POLISH grid directions, best first; ties keep the earlier one.
        let mut top: Vec<(f64, Vec3)> = Vec::with_capacity(POLISH + 1);
        for k in 0..GRID {
            let u = spiral_point(k, 1.0 - (k as f64 + 0.5) / GRID as f64);
            let s = self.score(&u);
            let pos = top.iter().position(|(t, _)| s > *t).unwrap_or(top.len());
            if pos < POLISH {
                top.insert(pos, (s, u));
                top.truncate(POLISH);
            }
        }
        let mut best = (f64::NEG_INFINITY, Vec3::z());
        for (s, u) in top {
            let polished = self.polish(u, s);
            if polished.0 > best.0 {
                best = polished;
            }
        }
        best.1
    }

    /// Deterministic compass search on the sphere around `u`: try eight tangent moves and take
    /// the first that improves; halve the step after a failure or after a few successes, so a
    /// walk along a ridge of the max–min score costs a bounded number of evaluations.
    fn polish(&self, mut u: Vec3, mut s: f64) -> (f64, Vec3) {
        let mut step = 0.06;
        let mut moved = 0;
        while step > 1e-7 {
            let helper = if u.x.abs() < 0.9 {
                Vec3::x()
            } else {
                Vec3::y()
            };
            let e1 = (helper - u * helper.dot(&u)).normalize();
            let e2 = u.cross(&e1);
            let d = std::f64::consts::FRAC_1_SQRT_2;
            let moves = [
                e1,
                -e1,
                e2,
                -e2,
                (e1 + e2) * d,
                (e1 - e2) * d,
                (-e1 + e2) * d,
                (-e1 - e2) * d,
            ];
            let improved = moves.iter().find_map(|m| {
                let v = (u + m * step).normalize();
                let sv = self.score(&v);
                (sv > s).then_some((sv, v))
            });
            match improved {
                Some((sv, v)) if moved < MOVES_PER_STEP => {
                    s = sv;
                    u = v;
                    moved += 1;
                }
                Some((sv, v)) => {
                    s = sv;
                    u = v;
                    moved = 0;
                    step *= 0.5;
                }
                None => {
                    moved = 0;
                    step *= 0.5;
                }
            }
        }
        (s, u)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const R: f64 = 2.0;

    fn min_pairwise(points: &[Vec3]) -> f64 {
        let mut m = f64::INFINITY;
        for (i, a) in points.iter().enumerate() {
            for b in &points[i + 1..] {
                m = m.min((a - b).norm());
            }
        }
        m
    }

    /// Distance from the origin to the nearest face of the convex hull (0 if outside or flat).
    fn hull_inradius(points: &[Vec3]) -> f64 {
        let faces = swarmhunt_shared::geometry::hull_faces(points);
        if faces.is_empty() {
            return 0.0;
        }
        faces
            .iter()
            .map(|(_, d)| *d)
            .fold(f64::INFINITY, f64::min)
            .max(0.0)
    }

    /// N for which the hovering-wake cylinder is clear at the default radius (2 m). 12 and 20
    /// are the icosahedron and the dodecahedron: no rotation of either fits (both need ≈ 2.40 m).
    fn feasible_at_2m(n: usize) -> bool {
        !matches!(n, 12 | 20)
    }

    #[test]
    fn every_n_gives_n_distinct_points_on_the_sphere() {
        for n in 1..=20 {
            let f = formation(n, R, Cylinder::HOVERING_WAKE);
            assert_eq!(f.len(), n, "n = {n}");
            for p in &f {
                assert!((p.norm() - R).abs() < 1e-9, "n = {n}: |p| = {}", p.norm());
            }
            assert!(min_pairwise(&f) > 1e-3 * R, "n = {n}: coincident points");
        }
    }

    #[test]
    fn solids_have_their_edge_pattern() {
        let phi = (1.0 + 5f64.sqrt()) / 2.0;
        // (n, edge / circumradius, neighbours per vertex)
        let table = [
            (4, (8.0f64 / 3.0).sqrt(), 3),
            (6, 2f64.sqrt(), 4),
            (8, 2.0 / 3f64.sqrt(), 3),
            (12, 2.0 / (phi * 5f64.sqrt()).sqrt(), 5),
            (20, 4.0 / (3f64.sqrt() * (1.0 + 5f64.sqrt())), 3),
        ];
        for (n, edge, degree) in table {
            let f = formation(n, R, Cylinder::HOVERING_WAKE);
            for (i, a) in f.iter().enumerate() {
                let d: Vec<f64> = f
                    .iter()
                    .enumerate()
                    .filter(|(j, _)| *j != i)
                    .map(|(_, b)| (a - b).norm())
                    .collect();
                let nearest = d.iter().copied().fold(f64::INFINITY, f64::min);
                assert!(
                    (nearest - edge * R).abs() < 1e-9,
                    "{}: edge {nearest}",
                    shape_name(n)
                );
                let count = d.iter().filter(|x| (**x - nearest).abs() < 1e-9).count();
                assert_eq!(count, degree, "{}: vertex {i}", shape_name(n));
            }
        }
    }

    #[test]
    fn shape_names() {
        let names: Vec<&str> = (1..=8).map(shape_name).collect();
        assert_eq!(
            names,
            [
                "single",
                "pair",
                "triangle",
                "tetrahedron",
                "spread",
                "octahedron",
                "spread",
                "cube"
            ]
        );
        assert_eq!(shape_name(12), "icosahedron");
        assert_eq!(shape_name(20), "dodecahedron");
        assert_eq!(shape_name(21), "spread");
    }

    #[test]
    fn horizontal_shapes_for_one_to_three() {
        let cyl = Cylinder::HOVERING_WAKE;
        let one = formation(1, R, cyl);
        assert_eq!(one, vec![Vec3::new(R, 0.0, 0.0)]);
        let two = formation(2, R, cyl);
        assert_eq!(two[0], Vec3::new(R, 0.0, 0.0));
        assert_eq!(two[1], Vec3::new(-R, 0.0, 0.0));
        let three = formation(3, R, cyl);
        for (i, p) in three.iter().enumerate() {
            assert!(p.z.abs() < 1e-12);
            let q = three[(i + 1) % 3];
            assert!(((p - q).norm() - R * 3f64.sqrt()).abs() < 1e-9);
        }
    }

    #[test]
    fn the_hovering_wake_is_clear_at_2m_where_possible() {
        let cyl = Cylinder::HOVERING_WAKE;
        for n in 1..=20 {
            let worst = worst_separation(&formation(n, R, cyl), cyl);
            let min_r = min_feasible_radius(n, cyl);
            if feasible_at_2m(n) {
                assert!(worst >= 1.0, "n = {n}: worst {worst}");
                assert!(min_r <= R, "n = {n}: min radius {min_r}");
            } else {
                assert!(
                    worst < 1.0,
                    "n = {n} fits after all: worst {worst}; update the table"
                );
                assert!(min_r > R && min_r < 2.5, "n = {n}: min radius {min_r}");
            }
        }
    }

    #[test]
    fn clear_at_the_min_feasible_radius_and_not_below_for_solids() {
        for cyl in [
            Cylinder::HOVERING_WAKE,
            Cylinder {
                radius_m: 0.5,
                half_height_m: 1.0,
            },
        ] {
            for n in 1..=20 {
                let min_r = min_feasible_radius(n, cyl);
                assert!(min_r.is_finite() && min_r > 0.0);
                let above = worst_separation(&formation(n, min_r * 1.001, cyl), cyl);
                assert!(above >= 1.0, "n = {n}, {cyl:?}: {above} at {min_r}");
                if matches!(n, 4 | 6 | 8 | 12 | 20) {
                    let below = worst_separation(&formation(n, min_r * 0.99, cyl), cyl);
                    assert!(below < 1.0, "n = {n}, {cyl:?}: {below} below {min_r}");
                }
            }
        }
    }

    #[test]
    fn no_vertex_straight_above_the_target() {
        // Cube on a vertex, icosahedron on a vertex, octahedron on a vertex: the search must tilt.
        let cyl = Cylinder::HOVERING_WAKE;
        for n in [6, 8, 12, 20] {
            let f = formation(n, 2.5, cyl);
            for p in &f {
                assert!(p.x.hypot(p.y) >= cyl.radius_m, "n = {n}: {p:?}");
            }
        }
    }

    #[test]
    fn target_inside_the_hull_for_four_or_more() {
        let cyl = Cylinder::HOVERING_WAKE;
        for n in 4..=20 {
            let f = formation(n, R, cyl);
            assert!(
                swarmhunt_shared::geometry::inside_convex_hull(&Vec3::zeros(), &f),
                "n = {n}"
            );
            // The tetrahedron's inradius R/3 is the smallest of the solids; no spread is worse.
            let inradius = hull_inradius(&f);
            assert!(inradius >= R / 3.0 - 1e-9, "n = {n}: inradius {inradius}");
        }
    }

    #[test]
    fn deterministic_bit_for_bit() {
        let bits = |f: &[Vec3]| -> Vec<u64> {
            f.iter()
                .flat_map(|p| [p.x, p.y, p.z])
                .map(f64::to_bits)
                .collect()
        };
        for n in 0..=24 {
            for radius in [1.0, R, 3.7] {
                let a = formation(n, radius, Cylinder::HOVERING_WAKE);
                let b = formation(n, radius, Cylinder::HOVERING_WAKE);
                assert_eq!(bits(&a), bits(&b), "n = {n}");
            }
        }
    }

    /// The grid + polish must be as good as a 60 000-direction scan (to 1e-3): the solids and
    /// the 6-, 13- and 17-point Fibonacci spreads under the hovering wake (unit cylinder at
    /// R = 2 m), the 13- and 14-point spreads under a 0.5 × ±1 cylinder. Not every spread: under
    /// the hovering wake the search ends 0.9e-2 short of the scan for 9 points and 1.5e-2 for
    /// 12 (local optima of the max–min score; 9 still fits at 2 m, 12 hunters take the
    /// icosahedron).
    #[test]
    fn orientation_search_matches_a_dense_scan() {
        let wake = Cylinder::HOVERING_WAKE.scaled(1.0 / R);
        let other = Cylinder {
            radius_m: 0.5,
            half_height_m: 1.0,
        };
        let mut cases: Vec<(&str, usize, Cylinder)> = [4, 6, 8, 12, 20]
            .into_iter()
            .map(|n| ("solid", n, wake))
            .collect();
        cases.extend([6, 13, 17].map(|n| ("spread", n, wake)));
        cases.extend([13, 14].map(|n| ("spread", n, other)));
        for (kind, n, cyl) in cases {
            let pts = if kind == "solid" {
                solid(n)
            } else {
                fibonacci_sphere(n)
            };
            let scorer = Scorer::new(&pts, cyl);
            let found = scorer.score(&scorer.best_up()).sqrt();
            let mut dense = 0.0f64;
            let m = 60_000;
            for k in 0..m {
                let u = spiral_point(k, 1.0 - (k as f64 + 0.5) / m as f64);
                dense = dense.max(scorer.score(&u).sqrt());
            }
            println!("{kind} {n}, {cyl:?}: search {found:.6}, scan {dense:.6}");
            assert!(
                found >= dense - 1e-3,
                "{kind} {n}, {cyl:?}: search {found} < scan {dense}"
            );
        }
    }

    #[test]
    fn cylinders_and_separations_by_hand() {
        let c = Cylinder::from(&AvoidanceCfg::default());
        assert_eq!(
            c,
            Cylinder {
                radius_m: 1.5,
                half_height_m: 3.5
            }
        );
        let g = c.grown(0.25, 0.5);
        assert_eq!((g.radius_m, g.half_height_m), (1.75, 4.0));
        let s = c.scaled(2.0);
        assert_eq!((s.radius_m, s.half_height_m), (3.0, 7.0));
        // max(|Δxy|/r, |Δz|/h).
        let cyl = Cylinder {
            radius_m: 2.0,
            half_height_m: 4.0,
        };
        let a = Vec3::new(1.0, 2.0, 3.0);
        let b = Vec3::new(-1.0, 1.0, -5.0);
        assert!((separation(&a, &Vec3::zeros(), cyl) - 5f64.sqrt() / 2.0).abs() < 1e-12);
        assert!((separation(&a, &b, cyl) - 2.0).abs() < 1e-12);
        assert!((separation(&b, &Vec3::zeros(), cyl) - 1.25).abs() < 1e-12);
        // The worst pair, the target included.
        assert!((worst_separation(&[a, b], cyl) - 5f64.sqrt() / 2.0).abs() < 1e-12);
        let c2 = Vec3::new(1.2, 2.0, 3.0);
        assert!((worst_separation(&[a, b, c2], cyl) - 0.1).abs() < 1e-12);
        assert_eq!(worst_separation(&[], cyl), f64::INFINITY);
        assert_eq!(ratio(1.0, 0.0), f64::INFINITY);
        assert_eq!(ratio(1.0, -1.0), f64::INFINITY);
        assert_eq!(ratio(1.0, 4.0), 0.25);
    }

    #[test]
    fn horizontal_min_radius_by_hand() {
        // One to three hunters level with the target: the target–vertex distance R binds, so
        // R ≥ r_sens.
        let cyl = Cylinder::HOVERING_WAKE;
        for n in 1..=3 {
            assert!((min_feasible_radius(n, cyl) - 0.9).abs() < 1e-12, "n = {n}");
        }
        let three = horizontal_ring(3);
        assert_eq!(three[0], Vec3::x());
        assert!((three[1] - Vec3::new(-0.5, 0.75f64.sqrt(), 0.0)).norm() < 1e-12);
        // A zero cylinder: nothing is ever inside, no radius is needed.
        let none = Cylinder {
            radius_m: 0.0,
            half_height_m: 1.0,
        };
        assert_eq!(min_feasible_radius(4, none), 0.0);
        // Not even a vertex straight above the target is inside a cylinder of no width.
        assert_eq!(worst_separation(&[Vec3::z()], none), f64::INFINITY);
    }

    /// Paper Fig. 12: the tetrahedron for 4 hunters stands on an edge, so no vertex is above
    /// another or above the target: vertices (±R√(2/3), 0, R/√3) and (0, ±R√(2/3), −R/√3), the
    /// first at azimuth 0.
    #[test]
    fn the_tetrahedron_stands_on_an_edge() {
        let f = formation(4, R, Cylinder::HOVERING_WAKE);
        let (a, b) = (R * (2.0f64 / 3.0).sqrt(), R / 3f64.sqrt());
        let want = [
            Vec3::new(a, 0.0, b),
            Vec3::new(-a, 0.0, b),
            Vec3::new(0.0, a, -b),
            Vec3::new(0.0, -a, -b),
        ];
        assert!((f[0] - want[0]).norm() < 1e-6, "{f:?}");
        for w in &want {
            assert!(
                f.iter().any(|p| (p - w).norm() < 1e-6),
                "{w:?} not in {f:?}"
            );
        }
        // The frame is a rotation: handedness kept.
        let triple = |p: &[Vec3]| (p[1] - p[0]).cross(&(p[2] - p[0])).dot(&(p[3] - p[0]));
        let body = solid(4);
        assert!(triple(&f) * triple(&body) > 0.0);
        assert!((triple(&f) - triple(&body) * R.powi(3)).abs() < 1e-9);
    }

    #[test]
    fn vertex_zero_at_azimuth_zero_and_rotations_kept() {
        let cyl = Cylinder::HOVERING_WAKE;
        for n in [4, 6, 8, 12, 20, 5, 13] {
            let f = formation(n, R, cyl);
            assert!(f[0].y.abs() < 1e-9 && f[0].x > 0.0, "n = {n}: {:?}", f[0]);
            // Pairwise distances are those of the unit solid, scaled: a rigid motion.
            if matches!(n, 4 | 6 | 8 | 12 | 20) {
                let unit = solid(n);
                for i in 0..n {
                    for j in 0..n {
                        let d = (f[i] - f[j]).norm();
                        assert!((d - R * (unit[i] - unit[j]).norm()).abs() < 1e-9, "n = {n}");
                    }
                }
            }
        }
        // A vertex on the axis (the frame's fallback): a perpendicular is picked, still a
        // rotation.
        let pts = [Vec3::z(), Vec3::x(), -Vec3::z()];
        for up in [Vec3::z(), Vec3::x(), Vec3::new(0.6, 0.0, 0.8)] {
            let framed = frame(&pts, up);
            for (p, q) in pts.iter().zip(&framed) {
                assert!((q.z - p.dot(&up)).abs() < 1e-12, "{up:?}");
                assert!((q.norm() - p.norm()).abs() < 1e-12);
            }
            let d = (framed[1] - framed[2]).norm();
            assert!((d - 2f64.sqrt()).abs() < 1e-12);
        }
    }

    #[test]
    fn spreads_are_fibonacci_when_it_fits_else_rings() {
        // The table in the module doc: the oriented Fibonacci spread fits for 5, 7, 9, 10, 11;
        // 13…19 take the two-ring layout.
        let cyl = Cylinder::HOVERING_WAKE;
        let unit = cyl.scaled(1.0 / R);
        for n in [5, 7, 9, 10, 11, 13, 14, 15, 16, 17, 18, 19] {
            let f = formation(n, R, cyl);
            let (fib, fib_worst) = fibonacci_oriented(n, unit);
            let (ring, ring_worst) = rings(n, unit).expect("n ≥ 5");
            let want = if n < 12 {
                assert!(fib_worst >= 1.0, "n = {n}: {fib_worst}");
                fib
            } else {
                assert!(fib_worst < 1.0 && ring_worst > fib_worst, "n = {n}");
                ring
            };
            let want: Vec<Vec3> = want.iter().map(|p| p * R).collect();
            assert_eq!(f, want, "n = {n}");
        }
    }

    #[test]
    fn degenerate_inputs() {
        assert!(formation(0, R, Cylinder::HOVERING_WAKE).is_empty());
        assert_eq!(
            formation(3, 0.0, Cylinder::HOVERING_WAKE),
            vec![Vec3::zeros(); 3]
        );
        assert_eq!(
            formation(2, f64::NAN, Cylinder::HOVERING_WAKE),
            vec![Vec3::zeros(); 2]
        );
        // Neither a negative nor an infinite radius is a sphere to put the vertices on, for any
        // kind of shape (ring, solid, spread).
        for n in [3, 8, 13] {
            for radius in [-R, f64::INFINITY, f64::NEG_INFINITY, 0.0] {
                assert_eq!(
                    formation(n, radius, Cylinder::HOVERING_WAKE),
                    vec![Vec3::zeros(); n],
                    "n = {n}, radius {radius}"
                );
            }
        }
        assert_eq!(min_feasible_radius(0, Cylinder::HOVERING_WAKE), 0.0);
        // A cylinder of zero size: nothing can be inside it; the shape is still on the sphere.
        let none = Cylinder {
            radius_m: 0.0,
            half_height_m: 0.0,
        };
        let f = formation(8, R, none);
        assert_eq!(f.len(), 8);
        assert!(f.iter().all(|p| (p.norm() - R).abs() < 1e-9));
        assert_eq!(worst_separation(&f, none), f64::INFINITY);
        assert_eq!(min_feasible_radius(8, none), 0.0);
    }

    /// The spread is the golden-angle spiral (module doc): heights evenly spaced,
    /// z_k = 1 − (2k + 1)/n, and each point turned from the one before by the golden angle
    /// 360°/φ² = 360°·(2 − φ) ≈ 137.508°.
    #[test]
    fn fibonacci_spread_turns_by_the_golden_angle() {
        let phi = (1.0 + 5f64.sqrt()) / 2.0;
        let golden_deg = 360.0 * (2.0 - phi);
        assert!((golden_deg - 137.507_764).abs() < 1e-6);
        for n in [5, 7, 13] {
            let f = fibonacci_sphere(n);
            for (k, p) in f.iter().enumerate() {
                assert!((p.norm() - 1.0).abs() < 1e-12, "n = {n}");
                assert!((p.z - (1.0 - (2 * k + 1) as f64 / n as f64)).abs() < 1e-12);
                if k > 0 {
                    let q = f[k - 1];
                    let turn = (p.y.atan2(p.x) - q.y.atan2(q.x))
                        .to_degrees()
                        .rem_euclid(360.0);
                    assert!(
                        (turn - golden_deg).abs() < 1e-9,
                        "n = {n}, k = {k}: {turn}°"
                    );
                }
            }
        }
    }

    /// The two-ring search is at least as good as the staggered layout built by hand (inner
    /// ring turned by half the equatorial spacing, alternately above and below), for the
    /// hovering wake at R = 2 m (unit cylinder 0.45 × ±1.75). The binding pairs, by hand:
    ///
    /// - 9 = 6 + 3, ρ = 0.58: an inner vertex and its equatorial neighbours, 30° apart in
    ///   azimuth: |Δxy| = √(1 + ρ² − 2ρ·cos 30°) = 0.5760, s = 1.2801;
    /// - 14 = 7 + 7, ρ = 0.6: two inner neighbours (7 is odd, so the last and the first are
    ///   both above): |Δxy| = 2ρ·sin(π/7) = 0.5207, s = 1.1570 (their |Δz| ≤ 1.6 < 1.75);
    /// - 16 = 12 + 4, ρ = 0.52: inner and equatorial vertex 15° apart:
    ///   |Δxy| = √(1 + ρ² − 2ρ·cos 15°) = 0.5156, s = 1.1458.
    ///
    /// The grid (`RING_RADII`, `RING_OFFSETS`) holds each of these layouts, so the search cannot
    /// do worse; for 14 and 16 `formation` takes the ring layout (the Fibonacci spread does not
    /// fit), so that is the separation the coordinator gets.
    #[test]
    fn ring_layout_at_least_the_staggered_one_by_hand() {
        let cyl = Cylinder::HOVERING_WAKE;
        let unit = cyl.scaled(1.0 / R);
        let r = unit.radius_m;
        let deg = |d: f64| d.to_radians();
        let cases = [
            (
                9,
                6,
                0.58,
                (1.0 + 0.58f64.powi(2) - 2.0 * 0.58 * deg(30.0).cos()).sqrt() / r,
            ),
            (
                14,
                7,
                0.6,
                2.0 * 0.6 * (std::f64::consts::PI / 7.0).sin() / r,
            ),
            (
                16,
                12,
                0.52,
                (1.0 + 0.52f64.powi(2) - 2.0 * 0.52 * deg(15.0).cos()).sqrt() / r,
            ),
        ];
        for (n, m, rho, want) in cases {
            let k = n - m;
            let z = (1.0f64 - rho * rho).sqrt();
            let half = std::f64::consts::PI / m as f64;
            let mut hand: Vec<Vec3> = (0..m)
                .map(|j| {
                    let a = std::f64::consts::TAU * j as f64 / m as f64;
                    Vec3::new(a.cos(), a.sin(), 0.0)
                })
                .collect();
            hand.extend((0..k).map(|j| {
                let a = half + std::f64::consts::TAU * j as f64 / k as f64;
                let zj = if j % 2 == 0 { z } else { -z };
                Vec3::new(rho * a.cos(), rho * a.sin(), zj)
            }));
            let hand_worst = worst_separation(&hand, unit);
            assert!(
                (hand_worst - want).abs() < 1e-12,
                "n = {n}: {hand_worst} ≠ {want}"
            );
            let (_, found) = rings(n, unit).expect("n ≥ 5");
            assert!(
                found >= want - 1e-9,
                "n = {n}: search {found} < by hand {want}"
            );
            if n >= 13 {
                let f = formation(n, R, cyl);
                assert!(worst_separation(&f, cyl) >= want - 1e-9, "n = {n}");
            }
        }
    }

    /// The two-ring spreads put the inner ring alternately above and below the equator (see
    /// `rings`): as many hunters above the target as below it, to one, so that the hull
    /// around the target is not lopsided.
    #[test]
    fn ring_spreads_are_balanced_above_and_below() {
        for n in 13..=19 {
            let f = formation(n, R, Cylinder::HOVERING_WAKE);
            let above = f.iter().filter(|p| p.z > 1e-9).count();
            let below = f.iter().filter(|p| p.z < -1e-9).count();
            assert!(above + below > 0, "n = {n}: no inner ring");
            assert!(
                above.abs_diff(below) <= 1,
                "n = {n}: {above} above, {below} below"
            );
        }
    }

    /// The orientation search maximises the quantity `formation` promises: the scorer's value
    /// for a direction is the squared worst separation (`worst_separation`) of the points turned
    /// so that direction is up, for tall and for flat cylinders.
    #[test]
    fn scorer_scores_the_squared_worst_separation() {
        let ups = [
            Vec3::z(),
            Vec3::x(),
            Vec3::new(0.6, 0.0, 0.8),
            Vec3::new(1.0, -2.0, 0.5).normalize(),
        ];
        for cyl in [
            Cylinder::HOVERING_WAKE.scaled(1.0 / R),
            Cylinder {
                radius_m: 0.3,
                half_height_m: 0.2,
            },
        ] {
            for pts in [solid(4), solid(8), fibonacci_sphere(7)] {
                let scorer = Scorer::new(&pts, cyl);
                for up in &ups {
                    let want = worst_separation(&frame(&pts, *up), cyl).powi(2);
                    let got = scorer.score(up);
                    assert!((got - want).abs() < 1e-12 * want, "{up:?}: {got} ≠ {want}");
                }
            }
        }
    }

    /// `frame` is a rotation that puts `up` on z for every `up`, also when vertex 0 lies on the
    /// axis and the documented fallback picks the x or the y axis (any perpendicular would do),
    /// whether `up` is a coordinate axis or tilted.
    #[test]
    fn frame_with_vertex_zero_on_the_axis_is_a_rotation() {
        for up in [
            Vec3::x(),
            Vec3::y(),
            -Vec3::y(),
            Vec3::z(),
            Vec3::new(0.6, 0.0, 0.8),
            Vec3::new(0.0, 0.8, 0.6),
            Vec3::new(1.0, 1.0, 1.0).normalize(),
        ] {
            let pts = [up, Vec3::new(0.3, -0.5, 0.2), Vec3::new(-1.0, 0.4, 0.7)];
            let framed = frame(&pts, up);
            assert!(
                (framed[0] - Vec3::z()).norm() < 1e-12,
                "{up:?}: {:?}",
                framed[0]
            );
            for (i, (p, q)) in pts.iter().zip(&framed).enumerate() {
                assert!((q.z - p.dot(&up)).abs() < 1e-12, "{up:?}");
                assert!((q.norm() - p.norm()).abs() < 1e-12, "{up:?}: {i}");
                for (p2, q2) in pts.iter().zip(&framed).skip(i + 1) {
                    assert!(((q - q2).norm() - (p - p2).norm()).abs() < 1e-12, "{up:?}");
                }
            }
            let triple = |p: &[Vec3]| (p[1] - p[0]).cross(&(p[2] - p[0])).dot(&p[0]);
            assert!(
                (triple(&framed) - triple(&pts)).abs() < 1e-12,
                "{up:?}: a mirror"
            );
        }
    }

    /// One vertex straight above the target, in a cylinder a little narrower than it is high
    /// (0.95 × ±1): level with the target it is 1/0.95 radii out, straight above only 1
    /// half-height. The search must turn it level (paper Fig. 12: no vertex above the target),
    /// although the pole is a local optimum (score 1) and the level directions lie on the far
    /// side of a valley.
    #[test]
    fn the_search_puts_a_lone_vertex_level_not_on_top() {
        let cyl = Cylinder {
            radius_m: 0.95,
            half_height_m: 1.0,
        };
        let f = orient(&[Vec3::z()], cyl);
        assert!(f[0].z.abs() < 1e-3, "{f:?}");
        let s = worst_separation(&f, cyl);
        assert!(s > (1.0 - 1e-6) / 0.95, "{s}");
    }

    /// A level shape is already optimal for a tall cylinder (every xy distance is as large as it
    /// can be): the search keeps it level, on the unit sphere.
    #[test]
    fn the_search_keeps_a_level_triangle_level() {
        let cyl = Cylinder::HOVERING_WAKE.scaled(1.0 / R);
        let f = orient(&horizontal_ring(3), cyl);
        for p in &f {
            assert!((p.norm() - 1.0).abs() < 1e-12, "{f:?}");
            assert!(p.z.abs() < 1e-6, "{f:?}");
        }
        assert!((f[0] - Vec3::x()).norm() < 1e-6, "{f:?}");
    }

    #[test]
    #[ignore = "prints the feasibility table"]
    fn print_feasibility_table() {
        let cyl = Cylinder::HOVERING_WAKE;
        for n in 1..=20 {
            let t = std::time::Instant::now();
            let f = formation(n, R, cyl);
            let dt = t.elapsed();
            let unit = cyl.scaled(1.0 / R);
            let fib = fibonacci_oriented(n, unit).1;
            let ring = rings(n, unit).map_or(f64::NAN, |r| r.1);
            let flat = f.iter().filter(|p| p.z == 0.0).count();
            let inner = f
                .iter()
                .find(|p| p.z != 0.0)
                .map_or(0.0, |p| p.x.hypot(p.y));
            if (4..=20).contains(&n) && flat > 0 {
                println!(
                    "   rings: {flat} on the equator, {} at rho {inner:.2} m",
                    n - flat
                );
            }
            println!(
                "{n:2} {:13} worst@2 {:.4} (fib {fib:.4} rings {ring:.4}) min_radius {:.4} \
                 inradius {:.3} {:?}",
                shape_name(n),
                worst_separation(&f, cyl),
                min_feasible_radius(n, cyl),
                hull_inradius(&f),
                dt
            );
        }
    }
}
