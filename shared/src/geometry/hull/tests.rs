//! The fast hull test against the enumeration that defines it, on random and degenerate sets.

use proptest::prelude::*;

use super::*;

fn same_answer(p: &Vec3, points: &[Vec3]) -> Result<(), TestCaseError> {
    let want = inside_by_enumeration(p, points);
    prop_assert_eq!(
        inside_convex_hull(p, points),
        want,
        "p = {:?}, points = {:?}",
        p,
        points
    );
    Ok(())
}

fn coord(range: f64) -> impl Strategy<Value = f64> {
    -range..range
}

fn point(range: f64) -> impl Strategy<Value = Vec3> {
    (coord(range), coord(range), coord(range)).prop_map(|(x, y, z)| Vec3::new(x, y, z))
}

/// Points on a sphere of radius `r` around `c`: a formation around its target.
fn on_sphere(n: usize) -> impl Strategy<Value = Vec<Vec3>> {
    prop::collection::vec((0.0..std::f64::consts::TAU, -1.0f64..1.0), n).prop_map(|v| {
        v.into_iter()
            .map(|(phi, z)| {
                let s = (1.0 - z * z).sqrt();
                Vec3::new(1.0, 2.0, 6.0) + Vec3::new(s * phi.cos(), s * phi.sin(), z) * 2.0
            })
            .collect()
    })
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 400, ..ProptestConfig::default() })]

    #[test]
    fn random_sets(points in prop::collection::vec(point(10.0), 4..28), p in point(12.0)) {
        same_answer(&p, &points)?;
    }

    #[test]
    fn formations_with_the_target_anywhere_near(
        points in (4usize..40).prop_flat_map(on_sphere),
        k in 0.0f64..1.3,
        dir in point(1.0),
    ) {
        // From the centre out through the surface: deep inside, near the faces, outside.
        same_answer(&(Vec3::new(1.0, 2.0, 6.0) + dir * (2.0 * k)), &points)?;
        same_answer(&points[0], &points)?;
    }

    #[test]
    fn lattice_points_with_coplanar_faces(
        pts in prop::collection::vec((0i8..3, 0i8..3, 0i8..3), 4..20),
        p in (0i8..5, 0i8..5, 0i8..5),
    ) {
        let f = |(x, y, z): (i8, i8, i8)| Vec3::new(f64::from(x), f64::from(y), f64::from(z));
        let points: Vec<Vec3> = pts.into_iter().map(f).collect();
        // On lattice points, faces, edges and vertices of the hull: every tie the tolerance sees.
        let p = f(p) * 0.5;
        same_answer(&p, &points)?;
    }

    #[test]
    fn coplanar_collinear_and_duplicate_sets(
        base in prop::collection::vec((coord(5.0), coord(5.0)), 4..20),
        tilt in point(1.0),
        flat in 0usize..4,
        thickness in prop::sample::select(vec![0.0, 1e-12, 1e-10, 1e-9, 1e-8, 1e-7, 1e-6, 1e-3]),
        p in point(6.0),
    ) {
        let points: Vec<Vec3> = base
            .iter()
            .enumerate()
            .map(|(i, &(u, v))| {
                let wobble = if i % 2 == 0 { thickness } else { -thickness };
                match flat {
                    0 => Vec3::new(u, v, 3.0 + wobble),                   // level
                    1 => Vec3::new(u, v, tilt.dot(&Vec3::new(u, v, 1.0)) + wobble), // tilted
                    2 => Vec3::new(u, 2.0 * u + wobble, -u),               // on a line
                    _ => Vec3::new(u.round(), v.round(), (u * v).round() * wobble), // duplicates
                }
            })
            .collect();
        same_answer(&p, &points)?;
        same_answer(&points[1], &points)?;
        same_answer(&((points[0] + points[1] + points[2]) / 3.0), &points)?;
    }
}

#[test]
fn tetrahedron_by_hand() {
    let pts = [
        Vec3::new(1.0, 1.0, 1.0),
        Vec3::new(1.0, -1.0, -1.0),
        Vec3::new(-1.0, 1.0, -1.0),
        Vec3::new(-1.0, -1.0, 1.0),
    ];
    assert!(inside_convex_hull(&Vec3::zeros(), &pts));
    assert!(!inside_convex_hull(&Vec3::new(2.0, 0.0, 0.0), &pts));
    assert!(!inside_convex_hull(&Vec3::zeros(), &pts[..3]));
    assert_eq!(hull_faces(&pts).len(), 4);
}

#[test]
fn the_fast_path_answers_for_formations() {
    // A fast path that always fell back would pass the comparisons and save nothing.
    for n in [4, 6, 8, 12, 20, 32, 64] {
        let points: Vec<Vec3> = (0..n)
            .map(|i| {
                let z = 1.0 - (2 * i + 1) as f64 / n as f64;
                let phi = 2.399_963 * i as f64;
                let s = (1.0 - z * z).sqrt();
                Vec3::new(s * phi.cos(), s * phi.sin(), z) * 2.0 + Vec3::new(0.0, 0.0, 6.0)
            })
            .collect();
        let centre = Vec3::new(0.1, -0.2, 6.05);
        assert_eq!(fast_answer(&centre, &points), Some(true), "n = {n}");
        assert_eq!(
            fast_answer(&Vec3::new(3.0, 0.0, 6.0), &points),
            Some(false),
            "n = {n}"
        );
        assert!(inside_by_enumeration(&centre, &points));
    }
}

#[test]
fn level_sets_are_answered_without_the_enumeration() {
    let ring: Vec<Vec3> = (0..16)
        .map(|i| {
            let a = std::f64::consts::TAU * f64::from(i) / 16.0;
            Vec3::new(8.0 * a.cos(), 8.0 * a.sin(), 6.0)
        })
        .collect();
    assert_eq!(fast_answer(&Vec3::new(0.0, 0.0, 6.0), &ring), Some(false));
    assert!(!inside_by_enumeration(&Vec3::new(0.0, 0.0, 6.0), &ring));
}
