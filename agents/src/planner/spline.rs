//! Centripetal Catmull–Rom spline through a path's control points (PSO*'s "3D spline").
//!
//! Hand-written rather than taken from a crate: the `splines` crate's Catmull–Rom is the uniform
//! kind (it can loop and overshoot where control points bunch up, which is exactly where a
//! detour bends), it needs phantom keys at both ends and a per-key interpolation mode, and it is
//! not a dependency of this crate. The centripetal form (α = ½) never forms cusps or
//! self-intersections within a piece, and written in Hermite form it is a dozen lines.

use swarmhunt_shared::geometry::Vec3;

/// Smallest knot interval: keeps coincident control points from dividing by zero.
const MIN_KNOT: f64 = 1e-9;

/// Samples the centripetal Catmull–Rom spline through `ctrl` at `segments + 1` points into
/// `out` (cleared first), evenly in the spline parameter: every piece between two control points
/// gets the same share of samples. The first sample is exactly `ctrl[0]`, the last exactly the
/// last control point. End tangents come from phantom points reflected through the end points.
///
/// Allocates only if `out` has less capacity than `segments + 1`.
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

/// Centripetal knot interval between two control points: |b − a|^½.
fn knot(a: &Vec3, b: &Vec3) -> f64 {
    (b - a).norm().sqrt().max(MIN_KNOT)
}

/// Hermite tangents (scaled to the unit parameter of the piece p1→p2) of the centripetal
/// Catmull–Rom curve through p0..p3.
fn tangents(p0: &Vec3, p1: &Vec3, p2: &Vec3, p3: &Vec3) -> (Vec3, Vec3) {
    let d01 = knot(p0, p1);
    let d12 = knot(p1, p2);
    let d23 = knot(p2, p3);
    let m1 = ((p1 - p0) / d01 - (p2 - p0) / (d01 + d12) + (p2 - p1) / d12) * d12;
    let m2 = ((p2 - p1) / d12 - (p3 - p1) / (d12 + d23) + (p3 - p2) / d23) * d12;
    (m1, m2)
}

/// Cubic Hermite piece from p1 (tangent m1) to p2 (tangent m2) at t ∈ [0, 1].
fn hermite(p1: &Vec3, m1: &Vec3, p2: &Vec3, m2: &Vec3, t: f64) -> Vec3 {
    let t2 = t * t;
    let t3 = t2 * t;
    p1 * (2.0 * t3 - 3.0 * t2 + 1.0)
        + m1 * (t3 - 2.0 * t2 + t)
        + p2 * (-2.0 * t3 + 3.0 * t2)
        + m2 * (t3 - t2)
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
