//! PSO* against standard PSO (SPEC §12): planning time per call, and the paper's Table 1 per
//! call. One standard-PSO call is one step (at most the lookahead, 1.5 m, with the shortcut on);
//! `swarmhunt bench pso` compares whole start→goal trajectories, the standard PSO stepped.
//!
//! Run: `cargo bench -p swarmhunt-agents --bench pso -- --warm-up-time 1 --measurement-time 3`.
//! Before the criterion runs, summaries are printed: per case the mean path length over 200
//! seeds, a rough mean time per call, the share of collision-free plans, and for Table 1 the
//! ratios standard PSO / PSO* (the paper normalises to PSO*); then PSO*'s collision-free share on
//! the random layouts for n_inter = 1–6. `-- --list` prints the summaries and skips the timing.
//!
//! Table 1 geometry: the paper lists x_s = y_s = 0 and a garbled goal (x_t = y_t = 0), with the
//! obstacles on the diagonal at (1,1), (2,2), (3,3), (6,6), r = 1. We take start (0, 0, 5) and
//! goal (8, 8, 5), cylinders 10 m tall, and no inflation (the paper's r_obs is the whole size).

use std::hint::black_box;
use std::time::Instant;

use criterion::{BenchmarkId, Criterion, criterion_group};
use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;
use swarmhunt_agents::planner::{PlanObstacle, PlanRequest, Planner, Pso, PsoStar};
use swarmhunt_shared::geometry::Vec3;
use swarmhunt_shared::scenario::PlannerCfg;

/// Body radius + default margin: what a hunter inflates obstacles by.
const INFLATE_M: f64 = 0.25 + 0.35;
const MAX_SPEED_MPS: f64 = 5.0;

fn bounds() -> (Vec3, Vec3) {
    (Vec3::new(-10.0, -10.0, 0.0), Vec3::new(10.0, 10.0, 12.0))
}

/// `count` cylinders at seeded random places near the line between start and goal.
fn random_cylinders(count: usize, start: &Vec3, goal: &Vec3, seed: u64) -> Vec<PlanObstacle> {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let along = Vec3::new(goal.x - start.x, goal.y - start.y, 0.0);
    let perp = Vec3::new(-along.y, along.x, 0.0).normalize();
    (0..count)
        .map(|_| {
            let t = rng.random_range(0.15..0.85);
            let off = rng.random_range(-2.5..2.5);
            let c = start + along * t + perp * off;
            PlanObstacle::Cylinder {
                center: Vec3::new(c.x, c.y, 0.0),
                radius: rng.random_range(0.3..0.7),
                height: rng.random_range(6.0..12.0),
            }
        })
        .collect()
}

fn table1_cases() -> Vec<(&'static str, Vec<PlanObstacle>)> {
    [
        ("obs_1_1", 1.0),
        ("obs_2_2", 2.0),
        ("obs_3_3", 3.0),
        ("obs_6_6", 6.0),
    ]
    .into_iter()
    .map(|(name, xy)| {
        let obstacle = PlanObstacle::Cylinder {
            center: Vec3::new(xy, xy, 0.0),
            radius: 1.0,
            height: 10.0,
        };
        (name, vec![obstacle])
    })
    .collect()
}

fn request<'a>(start: Vec3, goal: Vec3, obstacles: &'a [PlanObstacle]) -> PlanRequest<'a> {
    let (bounds_min, bounds_max) = bounds();
    PlanRequest {
        start,
        goal,
        obstacles,
        bounds_min,
        bounds_max,
    }
}

/// Mean path length (m), mean time per call (µs) and the share of collision-free plans over
/// `seeds` seeds.
fn summarise(planner: &mut dyn Planner, req: &PlanRequest<'_>, seeds: u64) -> (f64, f64, f64) {
    let (mut length, mut free) = (0.0, 0.0);
    let t0 = Instant::now();
    for seed in 0..seeds {
        let plan = planner.plan(req, &mut ChaCha8Rng::seed_from_u64(seed));
        length += plan.length;
        if plan.violation == 0.0 {
            free += 1.0;
        }
    }
    let us = t0.elapsed().as_secs_f64() * 1e6;
    let n = seeds as f64;
    (length / n, us / n, free / n)
}

fn print_table1() {
    let cfg = PlannerCfg::default();
    let no_tangent = PlannerCfg {
        tangent_rule: false,
        ..cfg.clone()
    };
    let (start, goal) = (Vec3::new(0.0, 0.0, 5.0), Vec3::new(8.0, 8.0, 5.0));
    println!("Table 1 (start (0,0,5), goal (8,8,5), r_obs = 1, no inflation, 200 seeds)");
    println!(
        "{:<8} {:>10} {:>10} {:>10} | {:>8} {:>8} {:>8} | {:>8} {:>8} | {:>6} {:>6}",
        "case",
        "L PSO*",
        "L PSO*-nt",
        "L PSO",
        "µs PSO*",
        "µs nt",
        "µs PSO",
        "L ratio",
        "t ratio",
        "free*",
        "freeP"
    );
    for (name, obs) in table1_cases() {
        let req = request(start, goal, &obs);
        let star = summarise(&mut PsoStar::new(&cfg, 0.0, MAX_SPEED_MPS), &req, 200);
        let nt = summarise(
            &mut PsoStar::new(&no_tangent, 0.0, MAX_SPEED_MPS),
            &req,
            200,
        );
        let pso = summarise(&mut Pso::new(&cfg, 0.0, MAX_SPEED_MPS), &req, 200);
        println!(
            "{:<8} {:>10.3} {:>10.3} {:>10.3} | {:>8.1} {:>8.1} {:>8.1} | {:>8.3} {:>8.2} | {:>6.2} {:>6.2}",
            name,
            star.0,
            nt.0,
            pso.0,
            star.1,
            nt.1,
            pso.1,
            pso.0 / star.0,
            pso.1 / star.1,
            star.2,
            pso.2
        );
    }
}

fn print_random() {
    let cfg = PlannerCfg::default();
    let (start, goal) = (Vec3::new(-8.0, -8.0, 2.0), Vec3::new(8.0, 8.0, 8.0));
    println!("Random cylinders (start (-8,-8,2), goal (8,8,8), inflation 0.6 m, 200 seeds)");
    println!(
        "{:<6} {:>8} {:>8} | {:>8} {:>8} | {:>6} {:>6}",
        "count", "L PSO*", "L PSO", "µs PSO*", "µs PSO", "free*", "freeP"
    );
    for count in [5usize, 20] {
        let obs = random_cylinders(count, &start, &goal, 7 + count as u64);
        let req = request(start, goal, &obs);
        let star = summarise(&mut PsoStar::new(&cfg, INFLATE_M, MAX_SPEED_MPS), &req, 200);
        let pso = summarise(&mut Pso::new(&cfg, INFLATE_M, MAX_SPEED_MPS), &req, 200);
        println!(
            "{:<6} {:>8.3} {:>8.3} | {:>8.1} {:>8.1} | {:>6.2} {:>6.2}",
            count, star.0, pso.0, star.1, pso.1, star.2, pso.2
        );
    }
}

/// The share of collision-free PSO* plans on the two random layouts by n_inter (eq 1), the
/// evidence quoted at `PlannerCfg::n_inter`.
fn print_n_inter() {
    let (start, goal) = (Vec3::new(-8.0, -8.0, 2.0), Vec3::new(8.0, 8.0, 8.0));
    println!("PSO* collision-free share by n_inter (random cylinders as above, 200 seeds)");
    println!("{:<8} {:>6} {:>6}", "n_inter", "5", "20");
    for n_inter in [1usize, 2, 3, 4, 5, 6] {
        let cfg = PlannerCfg {
            n_inter,
            ..PlannerCfg::default()
        };
        let free = [5usize, 20].map(|count| {
            let obs = random_cylinders(count, &start, &goal, 7 + count as u64);
            let req = request(start, goal, &obs);
            summarise(&mut PsoStar::new(&cfg, INFLATE_M, MAX_SPEED_MPS), &req, 200).2
        });
        println!("{:<8} {:>6.3} {:>6.3}", n_inter, free[0], free[1]);
    }
}

fn bench_random(c: &mut Criterion) {
    let cfg = PlannerCfg::default();
    let (start, goal) = (Vec3::new(-8.0, -8.0, 2.0), Vec3::new(8.0, 8.0, 8.0));
    let mut group = c.benchmark_group("plan_random");
    for count in [5usize, 20] {
        let obs = random_cylinders(count, &start, &goal, 7 + count as u64);
        let req = request(start, goal, &obs);
        let mut star = PsoStar::new(&cfg, INFLATE_M, MAX_SPEED_MPS);
        group.bench_with_input(BenchmarkId::new("pso_star", count), &req, |b, req| {
            b.iter(|| star.plan(black_box(req), &mut ChaCha8Rng::seed_from_u64(1)))
        });
        let mut pso = Pso::new(&cfg, INFLATE_M, MAX_SPEED_MPS);
        group.bench_with_input(BenchmarkId::new("pso", count), &req, |b, req| {
            b.iter(|| pso.plan(black_box(req), &mut ChaCha8Rng::seed_from_u64(1)))
        });
    }
    group.finish();
}

fn bench_table1(c: &mut Criterion) {
    let cfg = PlannerCfg::default();
    let no_tangent = PlannerCfg {
        tangent_rule: false,
        ..cfg.clone()
    };
    let (start, goal) = (Vec3::new(0.0, 0.0, 5.0), Vec3::new(8.0, 8.0, 5.0));
    let mut group = c.benchmark_group("table1");
    for (name, obs) in table1_cases() {
        let req = request(start, goal, &obs);
        let mut star = PsoStar::new(&cfg, 0.0, MAX_SPEED_MPS);
        group.bench_with_input(BenchmarkId::new("pso_star", name), &req, |b, req| {
            b.iter(|| star.plan(black_box(req), &mut ChaCha8Rng::seed_from_u64(1)))
        });
        let mut nt = PsoStar::new(&no_tangent, 0.0, MAX_SPEED_MPS);
        group.bench_with_input(
            BenchmarkId::new("pso_star_no_tangent", name),
            &req,
            |b, req| b.iter(|| nt.plan(black_box(req), &mut ChaCha8Rng::seed_from_u64(1))),
        );
        let mut pso = Pso::new(&cfg, 0.0, MAX_SPEED_MPS);
        group.bench_with_input(BenchmarkId::new("pso", name), &req, |b, req| {
            b.iter(|| pso.plan(black_box(req), &mut ChaCha8Rng::seed_from_u64(1)))
        });
    }
    group.finish();
}

criterion_group!(benches, bench_random, bench_table1);

fn main() {
    print_table1();
    print_random();
    print_n_inter();
    benches();
    Criterion::default().configure_from_args().final_summary();
}
