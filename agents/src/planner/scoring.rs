//! Scoring a path against the inflated obstacles (eq 7's sum and the length), the planners'
//! innermost loop, and a faster way to the same bits.

use swarmhunt_shared::geometry::Vec3;

use super::Inflated;
use super::lanes::{F4, LANES, Points};

/// Length (m) of the polyline `points` and Σ_k Σ_l max(1 − d_l/r_k, 0) over its segments; divide
/// the second by the segment count for eq 7's C_vio.
pub(crate) fn measure(points: &[Vec3], obs: &[Inflated]) -> (f64, f64) {
    let mut length = 0.0;
    let mut violation = 0.0;
    for w in points.windows(2) {
        length += (w[1] - w[0]).norm();
        for o in obs {
            violation += o.violation(&w[0], &w[1]);
        }
    }
    (length, violation)
}

/// When a score cannot matter, for [`measure_within`] to give up early.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) enum Matters {
    /// Always measure to the end.
    Always,
    /// Only a collision-free path shorter than this (m) matters.
    FreeAndShorter(f64),
    /// A collision-free path matters, or one whose cost `L + beta·(Σ / segments)` is below
    /// `cost` (`beta` ≥ 0).
    FreeOrCheaper { cost: f64, beta: f64 },
}

/// Segments per stretch whose box picks the obstacles worth testing.
const STRETCH: usize = 4;
/// Up to this many obstacles every segment is tested against all of them.
const FEW: usize = 4;

/// [`measure`], bit for bit, only faster: for each stretch of `STRETCH` segments the obstacles
/// whose box misses the stretch's box are dropped (each of their terms is the +0.0 that leaves
/// the sum as it is; the others are added in the same order). `near` is scratch space. It gives
/// up (`None`) as soon as the path certainly does not matter (see [`Matters`]): the length is a
/// sum of non-negative terms and never falls; the violation sum, once past 1e-6, cannot come
/// back to 0, as no term is below −1e-15, and cannot fall by more than 1e-15 per term left.
pub(crate) fn measure_within(
    points: &[Vec3],
    obs: &[Inflated],
    near: &mut Vec<usize>,
    matters: Matters,
) -> Option<(f64, f64)> {
    let mut length = 0.0;
    for w in points.windows(2) {
        length += (w[1] - w[0]).norm();
    }
    if let Matters::FreeAndShorter(b) = matters
        && !below(length, b)
    {
        return None;
    }
    let segments = points.len().saturating_sub(1);
    // With a few obstacles the boxes cost more than they save (`benches/hot.rs`): one stretch.
    let few = obs.len() <= FEW;
    let per = if few { segments.max(1) } else { STRETCH };
    // A finite length means every point is finite: then plain comparisons decide the boxes.
    let finite = length.is_finite();
    let trust_boxes = finite && !few;
    let mut violation = 0.0;
    // `near` holds first the obstacles whose box meets the whole path's (in order), then, after
    // them, those of the stretch at hand: an obstacle off the path is tested once, not once a
    // stretch.
    near.clear();
    if trust_boxes && !points.is_empty() {
        let (lo, hi) = box_of(points);
        near.extend((0..obs.len()).filter(|&k| obs[k].box_meets(&lo, &hi)));
    } else {
        near.extend(0..obs.len()); // a few obstacles, or non-finite points: no box to trust
    }
    let on_path = near.len();
    for c in 0..segments.div_ceil(per) {
        // Segments c·per .. up to (c + 1)·per: their points.
        let stretch = &points[c * per..=((c + 1) * per).min(segments)];
        let tested = if trust_boxes {
            near.truncate(on_path);
            let (lo, hi) = box_of(stretch);
            for i in 0..on_path {
                let k = near[i];
                if obs[k].box_meets(&lo, &hi) {
                    near.push(k);
                }
            }
            &near[on_path..]
        } else {
            &near[..on_path]
        };
        for w in stretch.windows(2) {
            for &k in tested {
                violation += if finite {
                    obs[k].violation_finite(&w[0], &w[1])
                } else {
                    obs[k].violation(&w[0], &w[1])
                };
            }
        }
        if violation > 1e-6
            && gives_up(
                matters,
                length,
                violation,
                segments,
                obs.len(),
                (c + 1) * per,
            )
        {
            return None;
        }
    }
    Some((length, violation))
}

/// Scratch space of [`measure_points`], kept from call to call.
#[derive(Debug, Clone, Default)]
pub(crate) struct Scratch {
    /// The obstacles near the path, then those near the stretch at hand (see `measure_within`).
    near: Vec<usize>,
    /// Each segment's length, padded.
    seg: Vec<f64>,
    /// The points as a list, for paths with non-finite points.
    list: Vec<Vec3>,
    /// Per obstacle in `near` and segment, how far the segment's box lies beyond the
    /// obstacle's (> 0: they miss), padded.
    gaps: Vec<f64>,
    /// Per segment the least of its gaps (> 0: it misses every obstacle's box), padded.
    least: Vec<f64>,
}

/// [`measure_within`] of `points`, bit for bit, the segment lengths four at a time (each as
/// `Vec3::norm` works it out, then added up one by one in order, as `measure_within` does).
#[inline(always)]
pub(crate) fn measure_points(
    points: &Points,
    obs: &[Inflated],
    scratch: &mut Scratch,
    matters: Matters,
) -> Option<(f64, f64)> {
    let segments = points.len.saturating_sub(1);
    let seg = &mut scratch.seg;
    seg.resize(segments + LANES, 0.0);
    let (x, y, z) = (&points.x, &points.y, &points.z);
    for j in (0..segments).step_by(LANES) {
        let dx = F4::load(x, j + 1) - F4::load(x, j);
        let dy = F4::load(y, j + 1) - F4::load(y, j);
        let dz = F4::load(z, j + 1) - F4::load(z, j);
        (F4::splat(0.0) + ((dx * dx + dy * dy) + dz * dz))
            .sqrt()
            .store(seg, j);
    }
    let mut length = 0.0;
    for &l in &seg[..segments] {
        length += l;
    }
    if let Matters::FreeAndShorter(b) = matters
        && !below(length, b)
    {
        return None;
    }
    if !length.is_finite() {
        // Non-finite points: the boxes cannot be trusted; the general loop copes.
        points.to_vec3s(&mut scratch.list);
        return measure_within(&scratch.list, obs, &mut scratch.near, matters);
    }
    // As `measure_within` with finite points: the obstacles whose box meets the path's (all of
    // them when there are a few), then per segment those whose box meets the segment's, in
    // order. Whether they meet is worked out first, four segments at a time: a segment's box
    // misses an obstacle's exactly when both ends lie beyond one face, that is when one of
    // the six gaps (bound − larger end, smaller end − bound) is above 0 (exact: for finite
    // numbers `a − b > 0` ⇔ `a > b`). Then its term is the +0.0 `violation_finite` would add.
    let few = obs.len() <= FEW;
    let per = if few { segments.max(1) } else { STRETCH };
    let Scratch {
        near, gaps, least, ..
    } = scratch;
    near.clear();
    if !few && points.len > 0 {
        let (lo, hi) = box_of_points(points, 0, points.len);
        near.extend((0..obs.len()).filter(|&k| obs[k].box_meets(&lo, &hi)));
    } else {
        near.extend(0..obs.len());
    }
    let stride = segments + LANES;
    gaps.resize(near.len() * stride, 0.0);
    least.resize(stride, 0.0);
    for j in (0..segments).step_by(LANES) {
        let (px, qx) = (F4::load(x, j), F4::load(x, j + 1));
        let (py, qy) = (F4::load(y, j), F4::load(y, j + 1));
        let (pz, qz) = (F4::load(z, j), F4::load(z, j + 1));
        let (hx, hy, hz) = (px.max_lanes(qx), py.max_lanes(qy), pz.max_lanes(qz));
        let (lx, ly, lz) = (px.min_lanes(qx), py.min_lanes(qy), pz.min_lanes(qz));
        let mut nearest = F4::splat(f64::INFINITY);
        for (slot, &k) in near.iter().enumerate() {
            let (lo, hi) = (&obs[k].lo, &obs[k].hi);
            let below = (F4::splat(lo.x) - hx)
                .max_lanes(F4::splat(lo.y) - hy)
                .max_lanes(F4::splat(lo.z) - hz);
            let above = (lx - F4::splat(hi.x))
                .max_lanes(ly - F4::splat(hi.y))
                .max_lanes(lz - F4::splat(hi.z));
            let gap = below.max_lanes(above);
            gap.store(gaps, slot * stride + j);
            nearest = nearest.min_lanes(gap);
        }
        nearest.store(least, j);
    }
    let mut violation = 0.0;
    for c in 0..segments.div_ceil(per) {
        let (first, last) = (c * per, ((c + 1) * per).min(segments));
        for j in first..last {
            if least[j] > 0.0 {
                continue; // beyond a face of every obstacle's box: every term is +0.0
            }
            let (p, q) = (points.at(j), points.at(j + 1));
            for (slot, &k) in near.iter().enumerate() {
                if gaps[slot * stride + j] <= 0.0 {
                    violation += obs[k].violation_in_box(&p, &q);
                }
            }
        }
        if violation > 1e-6
            && gives_up(
                matters,
                length,
                violation,
                segments,
                obs.len(),
                (c + 1) * per,
            )
        {
            return None;
        }
    }
    Some((length, violation))
}

/// [`box_of`] of the finite points `from..to` (at least one).
#[inline(always)]
fn box_of_points(points: &Points, from: usize, to: usize) -> (Vec3, Vec3) {
    let (mut lo, mut hi) = (points.at(from), points.at(from));
    for j in from + 1..to {
        let p = points.at(j);
        for a in 0..3 {
            if p[a] < lo[a] {
                lo[a] = p[a];
            }
            if p[a] > hi[a] {
                hi[a] = p[a];
            }
        }
    }
    (lo, hi)
}

/// The box of finite `points` (at least one), by plain comparisons: where `inf`/`sup` would
/// pick between +0 and −0 this may pick the other, which no comparison tells apart.
fn box_of(points: &[Vec3]) -> (Vec3, Vec3) {
    let (mut lo, mut hi) = (points[0], points[0]);
    for p in &points[1..] {
        for a in 0..3 {
            if p[a] < lo[a] {
                lo[a] = p[a];
            }
            if p[a] > hi[a] {
                hi[a] = p[a];
            }
        }
    }
    (lo, hi)
}

/// `x < limit`, false for NaN: a NaN length or cost never beats anything.
fn below(x: f64, limit: f64) -> bool {
    x < limit
}

/// With the violation sum at `violation` (> 1e-6) after the first `done` segments, is the
/// path certainly not one that matters?
fn gives_up(
    matters: Matters,
    length: f64,
    violation: f64,
    segments: usize,
    obstacles: usize,
    done: usize,
) -> bool {
    match matters {
        Matters::Always => false,
        Matters::FreeAndShorter(_) => true,
        Matters::FreeOrCheaper { cost, beta } => {
            // The least the sum can end at, then the cost as the planner computes it: each
            // operation rounds monotonically, so the real cost is no lower.
            let left = segments.saturating_sub(done) * obstacles;
            let least = violation - 1e-15 * left as f64 - 1e-12;
            let floor = length + beta * (least / segments.max(1) as f64);
            !below(floor, cost)
        }
    }
}

/// The planners' innermost functions, public only for the criterion benches
/// (`benches/hot.rs`), each beside the reference it must match. Not an API.
pub mod hot {
    use super::super::{PlanObstacle, inflate_into, spline};
    use super::{Inflated, Matters, Vec3, measure, measure_within};

    /// A path scorer over obstacles inflated by `inflate_m`.
    #[derive(Debug, Clone)]
    pub struct Scoring {
        obs: Vec<Inflated>,
        near: Vec<usize>,
    }

    impl Scoring {
        pub fn new(obstacles: &[PlanObstacle], inflate_m: f64) -> Self {
            let mut obs = Vec::new();
            inflate_into(obstacles, inflate_m, &mut obs);
            Self {
                obs,
                near: Vec::new(),
            }
        }

        /// Length and violation sum, as the planners compute them.
        pub fn measure(&mut self, path: &[Vec3]) -> (f64, f64) {
            measure_within(path, &self.obs, &mut self.near, Matters::Always)
                .unwrap_or((f64::NAN, f64::NAN))
        }

        /// The same, by the plain double loop.
        pub fn measure_reference(&self, path: &[Vec3]) -> (f64, f64) {
            measure(path, &self.obs)
        }
    }

    /// The centripetal spline's samples, as PSO* computes them.
    #[derive(Debug, Clone, Default)]
    pub struct Spline(spline::Sampler);

    impl Spline {
        pub fn sample(&mut self, ctrl: &[Vec3], segments: usize, out: &mut Vec<Vec3>) {
            self.0.sample(ctrl, segments, out);
        }

        /// The same, worked out afresh.
        pub fn sample_reference(ctrl: &[Vec3], segments: usize, out: &mut Vec<Vec3>) {
            spline::sample_centripetal(ctrl, segments, out);
        }
    }
}

#[cfg(test)]
mod tests {
    use proptest::prelude::*;

    use super::super::{PlanObstacle, inflate_into};
    use super::*;

    fn point(range: f64) -> impl Strategy<Value = Vec3> {
        (-range..range, -range..range, 0.0..10.0f64).prop_map(|(x, y, z)| Vec3::new(x, y, z))
    }

    fn obstacle() -> impl Strategy<Value = PlanObstacle> {
        (point(6.0), 0.1..1.5f64, 1.0..10.0f64, any::<bool>()).prop_map(|(c, r, h, sphere)| {
            if sphere {
                PlanObstacle::Sphere {
                    center: c,
                    radius: r,
                }
            } else {
                PlanObstacle::Cylinder {
                    center: Vec3::new(c.x, c.y, 0.0),
                    radius: r,
                    height: h,
                }
            }
        })
    }

    proptest! {
        #![proptest_config(ProptestConfig::with_cases(500))]

        /// Culled, the sums are the plain loop's bit for bit; with a bound, a path it gives up
        /// on is one the plain loop's figures say does not matter.
        #[test]
        fn the_culled_measure_is_the_plain_one(
            path in prop::collection::vec(point(6.0), 0..30),
            obstacles in prop::collection::vec(obstacle(), 0..40),
            bound in 5.0..40.0f64,
            beta in 0.0..50.0f64,
        ) {
            let mut obs = Vec::new();
            inflate_into(&obstacles, 0.4, &mut obs);
            let mut near = Vec::new();
            let (l, v) = measure(&path, &obs);
            let got = measure_within(&path, &obs, &mut near, Matters::Always);
            prop_assert_eq!(got.map(|(a, b)| (a.to_bits(), b.to_bits())), Some((l.to_bits(), v.to_bits())));
            let mut points = Points::default();
            points.set_len(path.len());
            for (j, p) in path.iter().enumerate() {
                (points.x[j], points.y[j], points.z[j]) = (p.x, p.y, p.z);
            }
            let mut scratch = Scratch::default();
            for matters in [Matters::Always, Matters::FreeAndShorter(bound), Matters::FreeOrCheaper { cost: bound, beta }] {
                let bits = |r: Option<(f64, f64)>| r.map(|(a, b)| (a.to_bits(), b.to_bits()));
                prop_assert_eq!(
                    bits(measure_points(&points, &obs, &mut scratch, matters)),
                    bits(measure_within(&path, &obs, &mut near, matters))
                );
            }
            let segments = path.len().saturating_sub(1).max(1) as f64;
            for matters in [Matters::FreeAndShorter(bound), Matters::FreeOrCheaper { cost: bound, beta }] {
                match measure_within(&path, &obs, &mut near, matters) {
                    Some((a, b)) => prop_assert_eq!((a.to_bits(), b.to_bits()), (l.to_bits(), v.to_bits())),
                    None => {
                        let free = v / segments == 0.0;
                        let cost = l + beta * (v / segments);
                        match matters {
                            Matters::FreeAndShorter(b) => prop_assert!(!(free && below(l, b))),
                            _ => prop_assert!(!free && !below(cost, bound)),
                        }
                    }
                }
            }
        }
    }
}
