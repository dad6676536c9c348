//! The planners' innermost functions (issue 32), each beside the reference it must match bit
//! for bit: path scoring (length and eq 7's violation sum) over growing obstacle counts, and the
//! centripetal spline's samples. Seeded inputs; benchmarks report, tests assert.
//!
//! Run: `cargo bench -p swarmhunt-agents --bench hot -- --warm-up-time 1 --measurement-time 3`.

use std::hint::black_box;

use criterion::{BenchmarkId, Criterion, criterion_group, criterion_main};
use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;
use swarmhunt_agents::planner::PlanObstacle;
use swarmhunt_agents::planner::hot::{Scoring, Spline};
use swarmhunt_shared::geometry::Vec3;

/// PSO*'s defaults: 4 intermediate waypoints, 24 segments.
const N_INTER: usize = 4;
const SEGMENTS: usize = 24;

/// Start, four seeded waypoints off the straight line, goal: a particle set's control points.
fn control_points(rng: &mut ChaCha8Rng) -> Vec<Vec3> {
    let (s, g) = (Vec3::new(-8.0, -8.0, 2.0), Vec3::new(8.0, 8.0, 8.0));
    let mut ctrl = vec![s];
    for k in 1..=N_INTER {
        let on = s + (g - s) * (k as f64 / (N_INTER + 1) as f64);
        let off = Vec3::new(
            rng.random_range(-2.0..2.0),
            rng.random_range(-2.0..2.0),
            rng.random_range(-1.0..1.0),
        );
        ctrl.push(on + off);
    }
    ctrl.push(g);
    ctrl
}

/// `count` obstacles over the arena: cylinders, and spheres where a hunter plans round a drone.
fn obstacles(count: usize, rng: &mut ChaCha8Rng) -> Vec<PlanObstacle> {
    (0..count)
        .map(|k| {
            let c = Vec3::new(
                rng.random_range(-9.0..9.0),
                rng.random_range(-9.0..9.0),
                0.0,
            );
            if k % 3 == 2 {
                PlanObstacle::Sphere {
                    center: c + Vec3::new(0.0, 0.0, rng.random_range(2.0..8.0)),
                    radius: 0.25,
                }
            } else {
                PlanObstacle::Cylinder {
                    center: c,
                    radius: rng.random_range(0.3..0.7),
                    height: rng.random_range(6.0..12.0),
                }
            }
        })
        .collect()
}

fn bench_scoring(c: &mut Criterion) {
    let mut rng = ChaCha8Rng::seed_from_u64(32);
    let mut path = Vec::new();
    Spline::sample_reference(&control_points(&mut rng), SEGMENTS, &mut path);
    let mut group = c.benchmark_group("measure");
    for count in [1usize, 10, 30, 90] {
        let mut scoring = Scoring::new(&obstacles(count, &mut rng), 0.6);
        assert_eq!(scoring.measure(&path), scoring.measure_reference(&path));
        group.bench_with_input(BenchmarkId::new("culled", count), &path, |b, p| {
            b.iter(|| scoring.measure(black_box(p)))
        });
        group.bench_with_input(BenchmarkId::new("reference", count), &path, |b, p| {
            b.iter(|| scoring.measure_reference(black_box(p)))
        });
    }
    group.finish();
}

fn bench_spline(c: &mut Criterion) {
    let mut rng = ChaCha8Rng::seed_from_u64(7);
    let ctrl = control_points(&mut rng);
    let mut out = Vec::with_capacity(SEGMENTS + 1);
    let mut spline = Spline::default();
    let mut group = c.benchmark_group("sample_centripetal");
    group.bench_function("sampler", |b| {
        b.iter(|| spline.sample(black_box(&ctrl), SEGMENTS, &mut out))
    });
    group.bench_function("reference", |b| {
        b.iter(|| Spline::sample_reference(black_box(&ctrl), SEGMENTS, &mut out))
    });
    group.finish();
}

criterion_group!(benches, bench_scoring, bench_spline);
criterion_main!(benches);
