//! PSO* without the tangent rule on `swarmhunt bench pso`'s cases (Table 1's four rows and
//! Fig. 9's five cylinders), as a plain program: a fingerprint of every plan's bits, the mean
//! length and the median time per plan. A deterministic load for instruction counts
//! (`valgrind --tool=cachegrind --cache-sim=no`) and a quick check that a faster planner plans
//! the same bits as an older build (the fingerprints must match).
//!
//! Run: `cargo bench -p swarmhunt-agents --bench plans -- --seeds 30`.

use std::time::Instant;

use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use swarmhunt_agents::planner::{PlanObstacle, PlanRequest, Planner, PsoStar};
use swarmhunt_shared::geometry::Vec3;
use swarmhunt_shared::scenario::PlannerCfg;

/// The cases of `swarmhunt bench pso`: (x, y, radius) of 10 m cylinders between (0, 0, 5) and
/// (10, 10, 5), no inflation.
const CASES: [(&str, &[[f64; 3]]); 5] = [
    ("obs (1,1)", &[[1.0, 1.0, 1.0]]),
    ("obs (2,2)", &[[2.0, 2.0, 1.0]]),
    ("obs (3,3)", &[[3.0, 3.0, 1.0]]),
    ("obs (6,6)", &[[6.0, 6.0, 1.0]]),
    (
        "fig9 multi",
        &[
            [2.5, 2.0, 0.8],
            [3.0, 5.5, 0.6],
            [4.5, 5.5, 1.0],
            [6.0, 3.5, 0.7],
            [7.5, 7.0, 0.9],
        ],
    ),
];

/// FNV-1a over 64-bit words.
fn mix(hash: &mut u64, word: u64) {
    for b in word.to_le_bytes() {
        *hash = (*hash ^ u64::from(b)).wrapping_mul(0x100_0000_01b3);
    }
}

fn main() {
    let mut seeds = 30u64;
    let mut args = std::env::args().skip(1);
    while let Some(a) = args.next() {
        if a == "--seeds" {
            seeds = args.next().and_then(|s| s.parse().ok()).unwrap_or(seeds);
        }
    }
    let cfg = PlannerCfg {
        tangent_rule: false,
        ..PlannerCfg::default()
    };
    let mut all = 0xcbf2_9ce4_8422_2325u64;
    for (name, cylinders) in CASES {
        let obstacles: Vec<PlanObstacle> = cylinders
            .iter()
            .map(|&[x, y, r]| PlanObstacle::Cylinder {
                center: Vec3::new(x, y, 0.0),
                radius: r,
                height: 10.0,
            })
            .collect();
        let req = PlanRequest {
            start: Vec3::new(0.0, 0.0, 5.0),
            goal: Vec3::new(10.0, 10.0, 5.0),
            obstacles: &obstacles,
            bounds_min: Vec3::new(-5.0, -5.0, 0.0),
            bounds_max: Vec3::new(15.0, 15.0, 12.0),
        };
        let mut planner = PsoStar::new(&cfg, 0.0, 5.0);
        let mut hash = 0xcbf2_9ce4_8422_2325u64;
        let (mut us, mut length, mut free) = (Vec::new(), 0.0, 0);
        for seed in 0..seeds {
            let mut rng = ChaCha8Rng::seed_from_u64(seed);
            let t = Instant::now();
            let plan = planner.plan(&req, &mut rng);
            us.push(t.elapsed().as_secs_f64() * 1e6);
            for p in &plan.path {
                p.iter().for_each(|c| mix(&mut hash, c.to_bits()));
            }
            for x in [plan.length, plan.violation, plan.cost] {
                mix(&mut hash, x.to_bits());
            }
            mix(&mut hash, plan.evaluations);
            // The RNG's state after the plan: what the next draw of a hunter would see.
            mix(&mut hash, rng.get_word_pos() as u64);
            length += plan.length;
            free += usize::from(plan.violation == 0.0);
        }
        us.sort_by(f64::total_cmp);
        let median = us.get(us.len() / 2).copied().unwrap_or(f64::NAN);
        println!(
            "{name:<11} L {:.4} m  free {free}/{seeds}  median {median:.1} µs  bits {hash:016x}",
            length / seeds.max(1) as f64
        );
        mix(&mut all, hash);
    }
    println!("all bits {all:016x}");
}
