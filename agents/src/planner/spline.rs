//! Centripetal Catmull–Rom spline through a path's control points (PSO*'s "3D spline").
//!
//! Hand-written rather than taken from a crate: the `splines` crate's Catmull–Rom is the uniform
//! kind (it can loop and overshoot where control points bunch up, which is exactly where a
//! detour bends), it needs phantom keys at both ends and a per-key interpolation mode, and it is
//! not a dependency of this crate. The centripetal form (α = ½) never forms cusps or
//! self-intersections within a piece, and written in Hermite form it is a dozen lines.

use swarmhunt_shared::geometry::Vec3;

use super::clamp_box;
use super::lanes::{F4, LANES, Points};

/// Smallest knot interval: keeps coincident control points from dividing by zero.
const MIN_KNOT: f64 = 1e-9;

/// Samples the centripetal Catmull–Rom spline through `ctrl` at `segments + 1` points into
/// `out` (cleared first), evenly in the spline parameter: every piece between two control points
/// gets the same share of samples. The first sample is exactly `ctrl[0]`, the last exactly the
/// last control point. End tangents come from phantom points reflected through the end points.
///
/// Allocates only if `out` has less capacity than `segments + 1`. The reference that [`Sampler`] is
/// tested against; the planners use the sampler.
pub(crate) fn sample_centripetal(ctrl: &[Vec3], segments: usize, out: &mut Vec<Vec3>) {
    out.clear();
    let pieces = ctrl.len().saturating_sub(1);
    if pieces == 0 {
        out.extend(ctrl.first().copied());
        return;
    }
    let segments = segments.max(1);
    let mut j = 0usize;
    for i in 0..pieces {
        let p1 = ctrl[i];
        let p2 = ctrl[i + 1];
        let p0 = if i > 0 { ctrl[i - 1] } else { p1 * 2.0 - p2 };
        let p3 = if i + 2 <= pieces {
            ctrl[i + 2]
        } else {
            p2 * 2.0 - p1
        };
        let (m1, m2) = tangents(&p0, &p1, &p2, &p3);
        let last_piece = i + 1 == pieces;
        while j <= segments {
            // Exact integer arithmetic first, so piece boundaries fall on whole numbers.
            let u = (j * pieces) as f64 / segments as f64;
            let local = u - i as f64;
            if local >= 1.0 && !last_piece {
                break;
            }
            out.push(hermite(&p1, &m1, &p2, &m2, local.clamp(0.0, 1.0)));
            j += 1;
        }
    }
}

/// [`sample_centripetal`] for many control polygons of one shape (the same number of control
/// points and of segments), bit for bit the same samples: where each sample falls and its four
/// Hermite weights depend only on the shape, so they are worked out once, and each knot
/// interval once rather than once per piece that uses it. PSO* scores every particle set of
/// every iteration through it.
#[derive(Debug, Clone, Default)]
pub(crate) struct Sampler {
    /// (control points, segments) the table is for.
    shape: (usize, usize),
    /// Per sample: its piece and the weights of p1, m1, p2, m2.
    table: Vec<(usize, [f64; 4])>,
    /// The control points with the phantom ends, their knot intervals, the pieces' tangents.
    ext: Vec<Vec3>,
    knots: Vec<f64>,
    tangents: Vec<(Vec3, Vec3)>,
    /// For [`Sampler::sample_clamped`]: per vector of samples, its piece and first sample,
    /// and the Hermite weights of its four lanes (those past the last sample are 0).
    chunks: Vec<(usize, usize)>,
    chunk_weights: Vec<[F4; 4]>,
    /// The control points with the phantom ends as lanes (x, y, z, 0), and their slopes and
    /// chords (see `sample_clamped_through`).
    ext4: Vec<F4>,
    slopes: Vec<F4>,
    chords: Vec<F4>,
}

impl Sampler {
    /// The samples of the centripetal spline through `ctrl` into `out` (cleared first).
    pub(crate) fn sample(&mut self, ctrl: &[Vec3], segments: usize, out: &mut Vec<Vec3>) {
        let pieces = ctrl.len().saturating_sub(1);
        if pieces == 0 {
            out.clear();
            out.extend(ctrl.first().copied());
            return;
        }
        self.reshape(ctrl.len(), segments);
        let ext = &mut self.ext;
        ext.clear();
        ext.push(ctrl[0] * 2.0 - ctrl[1]);
        ext.extend_from_slice(ctrl);
        ext.push(ctrl[pieces] * 2.0 - ctrl[pieces - 1]);
        self.knots.clear();
        self.knots
            .extend(ext.windows(2).map(|w| knot(&w[0], &w[1])));
        self.tangents.clear();
        for i in 0..pieces {
            let [p0, p1, p2, p3] = [ext[i], ext[i + 1], ext[i + 2], ext[i + 3]];
            let [d01, d12, d23] = [self.knots[i], self.knots[i + 1], self.knots[i + 2]];
            self.tangents
                .push(tangents_from_knots(&p0, &p1, &p2, &p3, d01, d12, d23));
        }
        out.clear();
        out.extend(self.table.iter().map(|&(i, [h00, h10, h01, h11])| {
            let (m1, m2) = &self.tangents[i];
            ctrl[i] * h00 + m1 * h10 + ctrl[i + 1] * h01 + m2 * h11
        }));
    }

    /// The tables for `len` control points and `segments` segments, if they are for another
    /// shape.
    #[inline]
    fn reshape(&mut self, len: usize, segments: usize) {
        if self.shape != (len, segments) {
            self.rebuild(len, segments);
        }
    }

    /// [`Sampler::reshape`]'s work, out of line: once per shape.
    #[inline(never)]
    fn rebuild(&mut self, len: usize, segments: usize) {
        let pieces = len.saturating_sub(1);
        self.shape = (len, segments);
        self.table = weights(pieces, segments);
        // Each piece's samples are a run of the table: a vector at its first sample, then
        // every LANES samples while the run lasts. A vector's lanes past the run are worked
        // out with this piece's points and overwritten by the next piece's vectors.
        let m = self.table.len();
        self.chunks.clear();
        let mut j = 0;
        while j < m {
            let i = self.table[j].0;
            let end = j + self.table[j..].iter().take_while(|e| e.0 == i).count();
            self.chunks.extend((j..end).step_by(LANES).map(|c| (i, c)));
            j = end;
        }
        let weight = |j: usize, c: usize| self.table.get(j).map_or(0.0, |e| e.1[c]);
        self.chunk_weights.clear();
        self.chunk_weights.extend(
            self.chunks
                .iter()
                .map(|&(_, j)| [0, 1, 2, 3].map(|c| F4([0, 1, 2, 3].map(|l| weight(j + l, c))))),
        );
        self.ext4.clear();
        self.ext4.resize(pieces + 3, F4::splat(0.0));
        self.knots.resize(pieces + 2, 0.0);
        self.slopes.clear();
        self.slopes.resize(pieces + 2, F4::splat(0.0));
        self.chords.clear();
        self.chords.resize(pieces + 1, F4::splat(0.0));
    }

    /// [`Sampler::sample`], each sample then limited to the box `lo..=hi` by
    /// [`super::clamp_box`], into `out`: bit for bit the same points. Each piece's knots and
    /// tangents are worked out on lanes (x, y, z, 0), then its samples per axis four at a time;
    /// every lane does the scalar code's operations in their order (the fourth of (x, y, z, 0)
    /// and the lanes past a piece's run compute on padding and are never read, or are
    /// overwritten).
    #[inline(always)]
    pub(crate) fn sample_clamped(
        &mut self,
        ctrl: &[Vec3],
        segments: usize,
        bounds: (&Vec3, &Vec3),
        out: &mut Points,
    ) {
        match ctrl {
            [] => out.set_len(0),
            [only] => {
                out.set_len(1);
                let q = clamp_box(only, bounds.0, bounds.1);
                (out.x[0], out.y[0], out.z[0]) = (q.x, q.y, q.z);
            }
            [first, middle @ .., last] => {
                self.sample_clamped_through(first, middle, last, segments, bounds, out);
            }
        }
    }

    /// [`Sampler::sample_clamped`] of the control points `first`, `middle`, `last`, read where
    /// they are: PSO* scores a particle set's particles between start and goal without copying
    /// them into one polygon first.
    #[inline(always)]
    pub(crate) fn sample_clamped_through(
        &mut self,
        first: &Vec3,
        middle: &[Vec3],
        last: &Vec3,
        segments: usize,
        (lo, hi): (&Vec3, &Vec3),
        out: &mut Points,
    ) {
        let pieces = middle.len() + 1;
        self.reshape(pieces + 1, segments);
        // The control points with the phantom ends, as `sample` builds them.
        let lanes = |p: &Vec3| F4([p.x, p.y, p.z, 0.0]);
        let two = F4::splat(2.0);
        let ext = &mut self.ext4[..pieces + 3];
        let (second, second_last) = (
            middle.first().unwrap_or(last),
            middle.last().unwrap_or(first),
        );
        ext[0] = lanes(first) * two - lanes(second);
        ext[1] = lanes(first);
        for (e, p) in ext[2..=pieces].iter_mut().zip(middle) {
            *e = lanes(p);
        }
        ext[pieces + 1] = lanes(last);
        ext[pieces + 2] = lanes(last) * two - lanes(second_last);
        // Knot intervals (`knot`): |b − a|^½, the norm as nalgebra sums it, 0 + ((x² + y²) + z²).
        let knot4 = |a: F4, b: F4| {
            let d = b - a;
            let [x, y, z, _] = (d * d).0;
            (0.0 + ((x + y) + z)).sqrt().sqrt().max(MIN_KNOT)
        };
        // `tangents_from_knots` of piece i is made of the slopes (P[k+1] − P[k]) / d[k] of
        // k = i, i + 1, i + 2 and the chords (P[k+2] − P[k]) / (d[k] + d[k+1]) of k = i, i + 1:
        // each worked out once here, though two or three pieces use it, by the same operations
        // on the same operands, so the same bits, with 13 divisions in place of 30 for five
        // pieces and none waiting on the piece before.
        let knots = &mut self.knots[..pieces + 2];
        for (d, w) in knots.iter_mut().zip(ext.windows(2)) {
            *d = knot4(w[0], w[1]);
        }
        let slopes = &mut self.slopes[..pieces + 2];
        for ((q, w), &d) in slopes.iter_mut().zip(ext.windows(2)).zip(knots.iter()) {
            *q = (w[1] - w[0]) / F4::splat(d);
        }
        let chords = &mut self.chords[..pieces + 1];
        for (k, c) in chords.iter_mut().enumerate() {
            *c = (ext[k + 2] - ext[k]) / F4::splat(knots[k] + knots[k + 1]);
        }
        // Piece by piece: its tangents, then its samples four at a time, clamped as they are
        // stored.
        out.set_len(self.table.len());
        let (ox, oy, oz) = (&mut out.x[..], &mut out.y[..], &mut out.z[..]);
        let mut chunks = self.chunks.iter().zip(&self.chunk_weights).peekable();
        for i in 0..pieces {
            let v12 = F4::splat(knots[i + 1]);
            let m1 = (slopes[i] - chords[i] + slopes[i + 1]) * v12;
            let m2 = (slopes[i + 1] - chords[i + 1] + slopes[i + 2]) * v12;
            let (p1, p2) = (ext[i + 1], ext[i + 2]);
            // Through memory: else the compiler works each lane out on its own, in scalars,
            // where the samples below take it from.
            let [p1, m1, p2, m2] = std::hint::black_box([p1, m1, p2, m2]);
            while let Some((&(_, j), w)) = chunks.next_if(|c| c.0.0 == i) {
                for (a, o) in [(0, &mut *ox), (1, &mut *oy), (2, &mut *oz)] {
                    let s = F4::splat(p1.0[a]) * w[0]
                        + F4::splat(m1.0[a]) * w[1]
                        + F4::splat(p2.0[a]) * w[2]
                        + F4::splat(m2.0[a]) * w[3];
                    s.clamp(lo[a], hi[a]).store(o, j);
                }
            }
        }
    }
}

/// Where [`sample_centripetal`]'s samples fall (piece and parameter), as Hermite weights.
fn weights(pieces: usize, segments: usize) -> Vec<(usize, [f64; 4])> {
    let segments = segments.max(1);
    let mut table = Vec::with_capacity(segments + 1);
    let mut j = 0usize;
    for i in 0..pieces {
        let last_piece = i + 1 == pieces;
        while j <= segments {
            let u = (j * pieces) as f64 / segments as f64;
            let local = u - i as f64;
            if local >= 1.0 && !last_piece {
                break;
            }
            table.push((i, hermite_weights(local.clamp(0.0, 1.0))));
            j += 1;
        }
    }
    table
}

/// Centripetal knot interval between two control points: |b − a|^½.
fn knot(a: &Vec3, b: &Vec3) -> f64 {
    (b - a).norm().sqrt().max(MIN_KNOT)
}

/// Hermite tangents (scaled to the unit parameter of the piece p1→p2) of the centripetal
/// Catmull–Rom curve through p0..p3.
fn tangents(p0: &Vec3, p1: &Vec3, p2: &Vec3, p3: &Vec3) -> (Vec3, Vec3) {
    let (d01, d12, d23) = (knot(p0, p1), knot(p1, p2), knot(p2, p3));
    tangents_from_knots(p0, p1, p2, p3, d01, d12, d23)
}

/// [`tangents`] with the knot intervals given.
fn tangents_from_knots(
    p0: &Vec3,
    p1: &Vec3,
    p2: &Vec3,
    p3: &Vec3,
    d01: f64,
    d12: f64,
    d23: f64,
) -> (Vec3, Vec3) {
    let m1 = ((p1 - p0) / d01 - (p2 - p0) / (d01 + d12) + (p2 - p1) / d12) * d12;
    let m2 = ((p2 - p1) / d12 - (p3 - p1) / (d12 + d23) + (p3 - p2) / d23) * d12;
    (m1, m2)
}

/// Cubic Hermite piece from p1 (tangent m1) to p2 (tangent m2) at t ∈ [0, 1].
fn hermite(p1: &Vec3, m1: &Vec3, p2: &Vec3, m2: &Vec3, t: f64) -> Vec3 {
    let [h00, h10, h01, h11] = hermite_weights(t);
    p1 * h00 + m1 * h10 + p2 * h01 + m2 * h11
}

/// The cubic Hermite basis at t: the weights of p1, m1, p2 and m2.
fn hermite_weights(t: f64) -> [f64; 4] {
    let t2 = t * t;
    let t3 = t2 * t;
    [
        2.0 * t3 - 3.0 * t2 + 1.0,
        t3 - 2.0 * t2 + t,
        -2.0 * t3 + 3.0 * t2,
        t3 - t2,
    ]
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn passes_through_every_control_point() {
        let ctrl = [
            Vec3::new(0.0, 0.0, 0.0),
            Vec3::new(1.0, 2.0, 0.5),
            Vec3::new(3.0, -1.0, 1.0),
            Vec3::new(4.0, 0.0, 2.0),
        ];
        let mut out = Vec::new();
        // 3 pieces, 4 samples each: control point k is sample 4k.
        sample_centripetal(&ctrl, 12, &mut out);
        assert_eq!(out.len(), 13);
        for (k, c) in ctrl.iter().enumerate() {
            assert!((out[4 * k] - c).norm() < 1e-12, "control point {k}");
        }
    }

    #[test]
    fn collinear_points_give_a_straight_line() {
        let ctrl: Vec<Vec3> = (0..5).map(|k| Vec3::new(k as f64, 0.0, 0.0)).collect();
        let mut out = Vec::new();
        sample_centripetal(&ctrl, 23, &mut out);
        assert_eq!(out.len(), 24);
        for w in out.windows(2) {
            assert!(w[0].y.abs() < 1e-12 && w[0].z.abs() < 1e-12);
            assert!(w[1].x > w[0].x, "monotone along the line");
        }
        assert_eq!(out[0], ctrl[0]);
        assert_eq!(out[23], ctrl[4]);
    }

    /// The centripetal Catmull–Rom piece P1→P2 in the Barry–Goldman pyramid form, knots spaced
    /// by |ΔP|^½, at parameter `f` ∈ [0, 1] of the piece: an independent construction of the
    /// same cubic.
    fn barry_goldman(p: [Vec3; 4], f: f64) -> Vec3 {
        let t0 = 0.0;
        let t1 = t0 + (p[1] - p[0]).norm().sqrt();
        let t2 = t1 + (p[2] - p[1]).norm().sqrt();
        let t3 = t2 + (p[3] - p[2]).norm().sqrt();
        let t = t1 + (t2 - t1) * f;
        let lerp = |a: Vec3, b: Vec3, ta: f64, tb: f64| {
            a * ((tb - t) / (tb - ta)) + b * ((t - ta) / (tb - ta))
        };
        let a1 = lerp(p[0], p[1], t0, t1);
        let a2 = lerp(p[1], p[2], t1, t2);
        let a3 = lerp(p[2], p[3], t2, t3);
        let b1 = lerp(a1, a2, t0, t2);
        let b2 = lerp(a2, a3, t1, t3);
        lerp(b1, b2, t1, t2)
    }

    fn point() -> impl proptest::strategy::Strategy<Value = Vec3> {
        use proptest::prelude::*;
        (-5.0..5.0f64, -5.0..5.0f64, -5.0..5.0f64).prop_map(|(x, y, z)| Vec3::new(x, y, z))
    }

    proptest::proptest! {
        #![proptest_config(proptest::prelude::ProptestConfig::with_cases(200))]
        #[test]
        fn samples_are_the_barry_goldman_curve(
            ctrl in proptest::collection::vec(point(), 2..7),
            segments in 1usize..40,
        ) {
            let mut out = Vec::new();
            sample_centripetal(&ctrl, segments, &mut out);
            let pieces = ctrl.len() - 1;
            proptest::prop_assert_eq!(out.len(), segments + 1);
            for (j, got) in out.iter().enumerate() {
                // Even in the spline parameter: sample j at u = j·pieces/segments.
                let u = (j * pieces) as f64 / segments as f64;
                let i = (u.floor() as usize).min(pieces - 1);
                // Phantom end points reflected through the ends.
                let p0 = if i > 0 { ctrl[i - 1] } else { ctrl[0] * 2.0 - ctrl[1] };
                let p3 = if i + 2 <= pieces {
                    ctrl[i + 2]
                } else {
                    ctrl[pieces] * 2.0 - ctrl[pieces - 1]
                };
                let want = barry_goldman([p0, ctrl[i], ctrl[i + 1], p3], u - i as f64);
                proptest::prop_assert!(
                    (got - want).norm() < 1e-9,
                    "sample {} of {}: {:?} vs {:?}", j, segments, got, want
                );
            }
        }
    }

    proptest::proptest! {
        #![proptest_config(proptest::prelude::ProptestConfig::with_cases(300))]
        #[test]
        fn the_sampler_is_bit_identical_to_sampling_afresh(
            polygons in proptest::collection::vec(proptest::collection::vec(point(), 1..7), 1..5),
            segments in 0usize..40,
        ) {
            // One sampler for every polygon, as PSO* uses it, shapes changing or not.
            let mut sampler = Sampler::default();
            let (mut want, mut got) = (Vec::new(), Vec::new());
            for ctrl in &polygons {
                sample_centripetal(ctrl, segments, &mut want);
                sampler.sample(ctrl, segments, &mut got);
                let bits = |v: &[Vec3]| v.iter().flat_map(|p| p.iter().map(|c| c.to_bits())).collect::<Vec<_>>();
                proptest::prop_assert_eq!(bits(&got), bits(&want));
            }
        }
    }

    proptest::proptest! {
        #![proptest_config(proptest::prelude::ProptestConfig::with_cases(300))]
        /// Four lanes at a time, then clamped: the scalar sampler's points clamped one by one,
        /// bit for bit, shapes changing or not, boxes cutting the curve or not (zero-width,
        /// inverted).
        #[test]
        fn the_lanes_are_the_scalar_sampler_clamped(
            polygons in proptest::collection::vec(proptest::collection::vec(point(), 0..9), 1..5),
            segments in 0usize..40,
            corners in (point(), point()),
            flat in proptest::prelude::any::<bool>(),
        ) {
            let (lo, mut hi) = corners;
            if flat {
                hi.x = lo.x;
            }
            let mut sampler = Sampler::default();
            let mut lanes = Sampler::default();
            let (mut want, mut got, mut points) = (Vec::new(), Vec::new(), Points::default());
            for ctrl in &polygons {
                sampler.sample(ctrl, segments, &mut want);
                for p in want.iter_mut() {
                    *p = clamp_box(p, &lo, &hi);
                }
                lanes.sample_clamped(ctrl, segments, (&lo, &hi), &mut points);
                points.to_vec3s(&mut got);
                let bits = |v: &[Vec3]| v.iter().flat_map(|p| p.iter().map(|c| c.to_bits())).collect::<Vec<_>>();
                proptest::prop_assert_eq!(bits(&got), bits(&want));
            }
        }
    }

    /// Coincident and far-out control points, infinities and NaN: every lane's clamp gives the
    /// scalar clamp's bits. (Not with a limit at ±0 met by a NaN or a zero of the other sign:
    /// there `f64::max`/`min` may return either zero, in the scalar code as much as in lanes.)
    #[test]
    fn the_lanes_clamp_special_values_as_clamp_box_does() {
        let (lo, hi) = (Vec3::new(-2.0, 0.5, -1.0), Vec3::new(-2.0, 3.0, 1.0));
        let big = Vec3::new(1e300, -1e300, 0.5);
        let polygons = [
            vec![
                Vec3::zeros(),
                Vec3::zeros(),
                Vec3::new(-0.0, 0.0, -0.0),
                big,
            ],
            vec![
                Vec3::new(f64::NAN, 1.0, 0.0),
                big,
                Vec3::new(f64::INFINITY, 0.0, 2.0),
            ],
            vec![Vec3::new(0.0, -0.0, 0.0), Vec3::new(-0.0, 0.0, 0.0)],
        ];
        let (mut sampler, mut lanes) = (Sampler::default(), Sampler::default());
        let (mut want, mut got, mut points) = (Vec::new(), Vec::new(), Points::default());
        for ctrl in &polygons {
            for segments in [1, 5, 24] {
                sampler.sample(ctrl, segments, &mut want);
                for p in want.iter_mut() {
                    *p = clamp_box(p, &lo, &hi);
                }
                lanes.sample_clamped(ctrl, segments, (&lo, &hi), &mut points);
                points.to_vec3s(&mut got);
                let bits = |v: &[Vec3]| {
                    v.iter()
                        .flat_map(|p| p.iter().map(|c| c.to_bits()))
                        .collect::<Vec<_>>()
                };
                assert_eq!(bits(&got), bits(&want), "{ctrl:?}, {segments}");
            }
        }
    }

    #[test]
    fn fewer_segments_than_pieces() {
        // One segment over three pieces: just the two ends.
        let ctrl = [
            Vec3::new(0.0, 0.0, 0.0),
            Vec3::new(1.0, 2.0, 0.5),
            Vec3::new(3.0, -1.0, 1.0),
            Vec3::new(4.0, 0.0, 2.0),
        ];
        let mut out = Vec::new();
        sample_centripetal(&ctrl, 1, &mut out);
        assert_eq!(out, vec![ctrl[0], ctrl[3]]);
        // Zero segments count as one.
        sample_centripetal(&ctrl, 0, &mut out);
        assert_eq!(out, vec![ctrl[0], ctrl[3]]);
        // Two control points: the straight segment, evenly.
        sample_centripetal(&ctrl[..2], 4, &mut out);
        for (k, p) in out.iter().enumerate() {
            assert!(
                (p - ctrl[1] * (k as f64 / 4.0)).norm() < 1e-12,
                "{k}: {p:?}"
            );
        }
    }

    #[test]
    fn coincident_and_degenerate_inputs_stay_finite() {
        let p = Vec3::new(1.0, 1.0, 1.0);
        let mut out = Vec::new();
        sample_centripetal(&[p, p, Vec3::new(2.0, 1.0, 1.0), p], 10, &mut out);
        assert_eq!(out.len(), 11);
        assert!(out.iter().all(|q| q.iter().all(|c| c.is_finite())));
        sample_centripetal(&[p], 10, &mut out);
        assert_eq!(out, vec![p]);
        sample_centripetal(&[], 10, &mut out);
        assert!(out.is_empty());
    }
}
