//! The downwash of every drone on every other, once per physics substep (issue 32): all at once
//! with the reach cull beside the per-drone reference it matches bit for bit, for the ring
//! scenarios' hunter counts. Seeded inputs; benchmarks report, tests assert.
//!
//! Run: `cargo bench -p swarmhunt-world --bench downwash -- --warm-up-time 1 --measurement-time 3`.

use std::hint::black_box;

use criterion::{BenchmarkId, Criterion, criterion_group, criterion_main};
use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;
use swarmhunt_shared::geometry::{Vec3, thrust_axis};
use swarmhunt_shared::scenario::{DownwashModel, VehicleCfg};
use swarmhunt_world::downwash::{Rotorcraft, downwash_accel, downwash_all};

/// `n` hovering hunters spread over a sphere of 2.5 m around a target at (0, 0, 6), slightly
/// tilted, plus the target: a held formation, where wakes overlap the most.
fn swarm(n: usize, v: &VehicleCfg) -> Vec<Rotorcraft> {
    let mut rng = ChaCha8Rng::seed_from_u64(n as u64);
    let hover = v.mass_kg * swarmhunt_shared::GRAVITY;
    (0..=n)
        .map(|i| {
            let z = 1.0 - (2 * i + 1) as f64 / (n + 1) as f64;
            let phi = 2.399_963 * i as f64;
            let s = (1.0 - z * z).sqrt();
            let position =
                Vec3::new(s * phi.cos(), s * phi.sin(), z) * 2.5 + Vec3::new(0.0, 0.0, 6.0);
            let (roll, pitch) = (rng.random_range(-0.1..0.1), rng.random_range(-0.1..0.1));
            Rotorcraft {
                position,
                thrust_axis: thrust_axis(roll, pitch, 0.0),
                thrust_n: hover,
            }
        })
        .collect()
}

fn bench_downwash(c: &mut Criterion) {
    let v = VehicleCfg::default();
    let mut group = c.benchmark_group("downwash");
    let mut out = Vec::new();
    for n in [8usize, 16, 32, 64] {
        let drones = swarm(n, &v);
        group.bench_with_input(BenchmarkId::new("all", n), &drones, |b, d| {
            b.iter(|| downwash_all(DownwashModel::Jet, black_box(d), &v, &mut out))
        });
        group.bench_with_input(BenchmarkId::new("per_drone", n), &drones, |b, d| {
            b.iter(|| {
                out.clear();
                out.extend(
                    d.iter()
                        .map(|x| downwash_accel(DownwashModel::Jet, x, d, &v)),
                );
            })
        });
    }
    group.finish();
}

criterion_group!(benches, bench_downwash);
criterion_main!(benches);
