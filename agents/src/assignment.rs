//! Vertex assignment (paper eq 22): hunter i gets the vertex whose direction from the target is
//! closest to its own, jointly, so that paths cross as little as possible (crossings put one
//! drone in another's downwash).
//!
//! The joint optimum is a maximum-weight perfect matching, solved with the maintained
//! Kuhn–Munkres of the `pathfinding` crate. That implementation needs an integer (`Ord`) weight,
//! so each cosine is scaled by [`COS_SCALE`] and rounded: the total found is then within
//! `n / (2 · COS_SCALE)` of the true optimum of Σ cos θ.

use pathfinding::kuhn_munkres::kuhn_munkres;
use pathfinding::matrix::Matrix;
use swarmhunt_shared::geometry::Vec3;

/// Cosines become integers `round(cos θ · COS_SCALE)` for the Hungarian solver.
pub const COS_SCALE: f64 = 1e6;

/// Eq 22: hunter i gets vertex `assignment[i]`; maximises Σ cos θ_ij between
/// unit(hunter_i − target) and unit(vertex_j).
///
/// Meant for as many hunters as vertices. A hunter exactly at the target (or a zero vertex) has
/// no direction: its cosines count as 0, so it takes whatever vertex is left over. With more
/// hunters than vertices only the first `vertex_offsets.len()` hunters are matched and the
/// result has that length; extra vertices are left free. Deterministic.
pub fn assign(hunters: &[Vec3], target: Vec3, vertex_offsets: &[Vec3]) -> Vec<usize> {
    let rows = hunters.len().min(vertex_offsets.len());
    if rows == 0 {
        return Vec::new();
    }
    let a: Vec<Vec3> = hunters[..rows]
        .iter()
        .map(|h| unit_or_zero(h - target))
        .collect();
    let v: Vec<Vec3> = vertex_offsets.iter().copied().map(unit_or_zero).collect();
    let weights = Matrix::from_fn(rows, v.len(), |(i, j)| scaled_cos(&a[i], &v[j]));
    kuhn_munkres(&weights).1
}

/// Σ cos θ of an assignment, in the solver's integer units divided back (for tests and logs).
pub fn total_cos(
    hunters: &[Vec3],
    target: Vec3,
    vertex_offsets: &[Vec3],
    assignment: &[usize],
) -> f64 {
    assignment
        .iter()
        .enumerate()
        .filter_map(|(i, &j)| Some((hunters.get(i)?, vertex_offsets.get(j)?)))
        .map(|(h, v)| unit_or_zero(h - target).dot(&unit_or_zero(*v)))
        .sum()
}

fn unit_or_zero(v: Vec3) -> Vec3 {
    let n = v.norm();
    if n > 1e-12 && n.is_finite() {
        v / n
    } else {
        Vec3::zeros()
    }
}

/// NaN maps to 0 (saturating cast), so a bad input cannot make the solver loop.
fn scaled_cos(a: &Vec3, b: &Vec3) -> i64 {
    (a.dot(b).clamp(-1.0, 1.0) * COS_SCALE).round() as i64
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::formation::{Cylinder, formation};
    use proptest::prelude::*;

    fn brute_force_best(hunters: &[Vec3], target: Vec3, vertices: &[Vec3]) -> f64 {
        fn permute(
            k: usize,
            perm: &mut Vec<usize>,
            best: &mut f64,
            eval: &dyn Fn(&[usize]) -> f64,
        ) {
            if k == perm.len() {
                *best = best.max(eval(perm));
                return;
            }
            for i in k..perm.len() {
                perm.swap(k, i);
                permute(k + 1, perm, best, eval);
                perm.swap(k, i);
            }
        }
        let mut perm: Vec<usize> = (0..hunters.len()).collect();
        let mut best = f64::NEG_INFINITY;
        permute(0, &mut perm, &mut best, &|p| {
            total_cos(hunters, target, vertices, p)
        });
        best
    }

    fn is_permutation(a: &[usize], n: usize) -> bool {
        let mut seen = vec![false; n];
        a.len() == n
            && a.iter()
                .all(|&j| j < n && !std::mem::replace(&mut seen[j], true))
    }

    fn vec3() -> impl Strategy<Value = Vec3> {
        (-10.0..10.0f64, -10.0..10.0f64, -10.0..10.0f64).prop_map(|(x, y, z)| Vec3::new(x, y, z))
    }

    proptest! {
        #![proptest_config(ProptestConfig::with_cases(200))]
        #[test]
        fn hungarian_equals_brute_force(
            (hunters, vertices, target) in (1usize..=7).prop_flat_map(|n| (
                proptest::collection::vec(vec3(), n),
                proptest::collection::vec(vec3(), n),
                vec3(),
            ))
        ) {
            let n = hunters.len();
            let got = assign(&hunters, target, &vertices);
            prop_assert!(is_permutation(&got, n));
            let total = total_cos(&hunters, target, &vertices, &got);
            let best = brute_force_best(&hunters, target, &vertices);
            // Rounding to 1e-6 per entry can cost at most n · 1e-6 of the optimum.
            prop_assert!(total >= best - n as f64 / COS_SCALE - 1e-12, "{total} < {best}");
        }
    }

    #[test]
    fn square_corners_take_the_nearest_directions() {
        let target = Vec3::new(1.0, -2.0, 3.0);
        // Four vertices along ±x, ±y (in a scrambled order), hunters at the corners of a square
        // turned by a little less than 45° so each one has a unique nearest vertex.
        let vertices = [
            Vec3::new(0.0, -2.0, 0.0),
            Vec3::new(2.0, 0.0, 0.0),
            Vec3::new(0.0, 2.0, 0.0),
            Vec3::new(-2.0, 0.0, 0.0),
        ];
        let hunters: Vec<Vec3> = [10.0f64, 100.0, 190.0, 280.0]
            .iter()
            .map(|deg| {
                let a = deg.to_radians();
                target + Vec3::new(5.0 * a.cos(), 5.0 * a.sin(), 0.5)
            })
            .collect();
        assert_eq!(assign(&hunters, target, &vertices), vec![1, 2, 3, 0]);
    }

    #[test]
    fn square_corners_get_the_tetrahedron_vertices_above_and_below_them() {
        // The default tetrahedron stands on an edge, so its xy shadow is a square: hunters at that
        // square's corners (level with the target, 6 m out, in a shuffled order) each take the
        // vertex over or under their corner.
        let target = Vec3::new(-3.0, 2.0, 4.0);
        let verts = formation(4, 2.0, Cylinder::HOVERING_WAKE);
        let order = [2, 0, 3, 1];
        let hunters: Vec<Vec3> = order
            .iter()
            .map(|&j| {
                let v = verts[j];
                target + Vec3::new(v.x, v.y, 0.0).normalize() * 6.0
            })
            .collect();
        assert_eq!(assign(&hunters, target, &verts), order);
    }

    #[test]
    fn tetrahedron_hunters_near_their_vertices_keep_them() {
        let target = Vec3::new(5.0, 5.0, 3.0);
        let verts = formation(4, 2.0, Cylinder::HOVERING_WAKE);
        // Hunter i stands 3 m out in the direction of vertex (i + 1) % 4, slightly disturbed.
        let hunters: Vec<Vec3> = (0..4)
            .map(|i| target + verts[(i + 1) % 4] * 1.5 + Vec3::new(0.1, -0.05, 0.02))
            .collect();
        assert_eq!(assign(&hunters, target, &verts), vec![1, 2, 3, 0]);
    }

    #[test]
    fn small_and_degenerate_cases() {
        let t = Vec3::new(1.0, 1.0, 1.0);
        assert!(assign(&[], t, &[]).is_empty());
        assert_eq!(assign(&[Vec3::zeros()], t, &[Vec3::x()]), vec![0]);
        // A hunter exactly at the target takes what is left.
        let verts = [Vec3::x(), -Vec3::x()];
        let hunters = [t, t - Vec3::x() * 3.0];
        assert_eq!(assign(&hunters, t, &verts), vec![0, 1]);
        // NaN input does not hang or panic.
        let got = assign(&[Vec3::new(f64::NAN, 0.0, 0.0), t + Vec3::x()], t, &verts);
        assert!(is_permutation(&got, 2));
        // More hunters than vertices: the first ones are matched.
        assert_eq!(
            assign(&[t + Vec3::x(), t - Vec3::x()], t, &[-Vec3::x()]).len(),
            1
        );
    }

    #[test]
    fn eq_22_total_cos_by_hand() {
        let target = Vec3::new(1.0, 1.0, 1.0);
        let verts = [Vec3::x() * 2.0, Vec3::y() * 3.0, -Vec3::x()];
        let hunters = [
            target + Vec3::new(1.0, 1.0, 0.0),  // 45° from +x and from +y
            target + Vec3::new(0.0, 5.0, 0.0),  // along +y
            target + Vec3::new(-4.0, 0.0, 3.0), // cos 0.8 to −x
        ];
        let h = std::f64::consts::FRAC_1_SQRT_2;
        let total = total_cos(&hunters, target, &verts, &[0, 1, 2]);
        assert!((total - (h + 1.0 + 0.8)).abs() < 1e-12, "{total}");
        let total = total_cos(&hunters, target, &verts, &[2, 0, 1]);
        assert!((total + h).abs() < 1e-12, "{total}");
        // Out-of-range indices are skipped; a hunter on the target has no direction (0).
        assert!((total_cos(&hunters, target, &verts, &[1, 7]) - h).abs() < 1e-12);
        assert_eq!(total_cos(&[target], target, &verts, &[0]), 0.0);
        // Down to 1e-12 m off the target a hunter has no direction either; beyond, it has.
        let o = Vec3::zeros();
        assert_eq!(total_cos(&[Vec3::x() * 1e-12], o, &verts, &[0]), 0.0);
        assert_eq!(total_cos(&[Vec3::x() * 2e-12], o, &verts, &[0]), 1.0);
        assert_eq!(
            total_cos(&[Vec3::x() * f64::INFINITY], o, &verts, &[0]),
            0.0
        );
        // Cosines as the solver's integers.
        assert_eq!(scaled_cos(&Vec3::x(), &Vec3::x()), 1_000_000);
        assert_eq!(scaled_cos(&Vec3::x(), &-Vec3::x()), -1_000_000);
        assert_eq!(scaled_cos(&Vec3::x(), &Vec3::new(h, h, 0.0)), 707_107);
        assert_eq!(
            scaled_cos(&Vec3::x(), &Vec3::new(-0.25, 0.0, 0.0)),
            -250_000
        );
    }

    #[test]
    fn deterministic() {
        let target = Vec3::zeros();
        let verts = formation(12, 2.0, Cylinder::HOVERING_WAKE);
        let hunters: Vec<Vec3> = (0..12)
            .map(|i| {
                Vec3::new(
                    (i as f64 * 1.7).sin(),
                    (i as f64 * 0.9).cos(),
                    0.1 * i as f64,
                )
            })
            .collect();
        let a = assign(&hunters, target, &verts);
        for _ in 0..5 {
            assert_eq!(assign(&hunters, target, &verts), a);
        }
    }
}
