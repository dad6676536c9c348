//! The geometry of the capture check and the collision checks (issue 32): `Solid::clearance`
//! and the convex-hull test, the fast one beside the O(n⁴) enumeration that defines its answer,
//! over formation sizes. Seeded inputs; benchmarks report, tests assert.
//!
//! Run: `cargo bench -p swarmhunt-shared --bench geometry -- --warm-up-time 1 --measurement-time 3`.

use std::hint::black_box;

use criterion::{BenchmarkId, Criterion, criterion_group, criterion_main};
use swarmhunt_shared::geometry::{Solid, Vec3, hull_faces, inside_convex_hull};

/// `n` points spread evenly over a sphere of 2 m around (0, 0, 6): a formation.
fn formation(n: usize) -> Vec<Vec3> {
    (0..n)
        .map(|i| {
            let z = 1.0 - (2 * i + 1) as f64 / n as f64;
            let phi = 2.399_963 * i as f64;
            let s = (1.0 - z * z).sqrt();
            Vec3::new(s * phi.cos(), s * phi.sin(), z) * 2.0 + Vec3::new(0.0, 0.0, 6.0)
        })
        .collect()
}

/// The enumeration's answer, as `inside_convex_hull` defined it before it had a fast path.
fn inside_by_enumeration(p: &Vec3, points: &[Vec3]) -> bool {
    let faces = hull_faces(points);
    faces.len() >= 4 && faces.iter().all(|(n, d)| n.dot(p) <= d + 1e-9)
}

fn bench_hull(c: &mut Criterion) {
    let target = Vec3::new(0.1, -0.2, 6.05);
    let mut group = c.benchmark_group("inside_convex_hull");
    for n in [8usize, 16, 32, 64] {
        let points = formation(n);
        assert_eq!(
            inside_convex_hull(&target, &points),
            inside_by_enumeration(&target, &points)
        );
        group.bench_with_input(BenchmarkId::new("fast", n), &points, |b, pts| {
            b.iter(|| inside_convex_hull(black_box(&target), black_box(pts)))
        });
        if n <= 32 {
            group.bench_with_input(BenchmarkId::new("enumeration", n), &points, |b, pts| {
                b.iter(|| inside_by_enumeration(black_box(&target), black_box(pts)))
            });
        }
    }
    group.finish();
}

fn bench_clearance(c: &mut Criterion) {
    let cylinder = Solid::Cylinder {
        center: Vec3::new(1.0, 2.0, 0.0),
        radius_m: 0.5,
        height_m: 8.0,
    };
    let sphere = Solid::Sphere {
        center: Vec3::new(1.0, 2.0, 5.0),
        radius_m: 0.8,
    };
    // Beside, above the rim, above the top, inside.
    let points = [
        Vec3::new(3.0, 2.5, 4.0),
        Vec3::new(2.0, 3.0, 9.0),
        Vec3::new(1.1, 2.0, 9.5),
        Vec3::new(1.2, 2.1, 3.0),
    ];
    let mut group = c.benchmark_group("clearance");
    for (name, solid) in [("cylinder", cylinder), ("sphere", sphere)] {
        group.bench_function(name, |b| {
            b.iter(|| {
                points
                    .iter()
                    .map(|p| black_box(&solid).clearance(black_box(p)).0)
                    .sum::<f64>()
            })
        });
    }
    group.finish();
}

criterion_group!(benches, bench_hull, bench_clearance);
criterion_main!(benches);
