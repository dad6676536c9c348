//! The switches the `paper` profile flips (shared/src/scenario/profile.rs), each against its
//! default: PSO*'s ranking (`planner.ranking`), its straight-line shortcut (`planner.shortcut`)
//! and the controller's acceleration limit (`control.accel_limit`).

use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use swarmhunt_agents::control::CascadePi;
use swarmhunt_agents::planner::{PlanObstacle, PlanRequest, Planner, PsoStar, min_clearance};
use swarmhunt_shared::GRAVITY;
use swarmhunt_shared::geometry::{Vec3, thrust_axis};
use swarmhunt_shared::scenario::{AccelLimit, ControlCfg, PlannerCfg, Ranking, VehicleCfg};

const INFLATE_M: f64 = 0.6;

/// From (−5, 0, 5) to (5, 0, 5) past a cylinder of radius 0.5 at the origin.
fn blocked<'a>(obstacles: &'a [PlanObstacle]) -> PlanRequest<'a> {
    PlanRequest {
        start: Vec3::new(-5.0, 0.0, 5.0),
        goal: Vec3::new(5.0, 0.0, 5.0),
        obstacles,
        bounds_min: Vec3::new(-10.0, -10.0, 0.0),
        bounds_max: Vec3::new(10.0, 10.0, 12.0),
    }
}

fn post() -> [PlanObstacle; 1] {
    [PlanObstacle::Cylinder {
        center: Vec3::zeros(),
        radius: 0.5,
        height: 10.0,
    }]
}

/// Each seed's plan: (collision-free?, length, cost).
fn plans(cfg: &PlannerCfg, req: &PlanRequest<'_>, seeds: u64) -> Vec<(bool, f64, f64)> {
    let mut planner = PsoStar::new(cfg, INFLATE_M, 5.0);
    (0..seeds)
        .map(|seed| {
            let plan = planner.plan(req, &mut ChaCha8Rng::seed_from_u64(seed));
            let free = min_clearance(&plan.path, req.obstacles, INFLATE_M) >= 0.0;
            (free, plan.length, plan.cost)
        })
        .collect()
}

/// Ranked by J alone (eq 6), PSO* trades a little violation for length: some plans graze the
/// inflated obstacle, and on average they are shorter and cheaper in J than the
/// feasibility-first plans, which all keep clear. This is why the default ranks feasibility
/// first.
#[test]
fn ranking_by_cost_alone_lets_plans_graze_the_obstacle() {
    let obs = post();
    let req = blocked(&obs);
    let base = PlannerCfg {
        tangent_rule: false,
        ..PlannerCfg::default()
    };
    let by_cost = PlannerCfg {
        ranking: Ranking::Cost,
        ..base.clone()
    };
    let first = plans(&base, &req, 20);
    let cost = plans(&by_cost, &req, 20);
    assert!(first.iter().all(|p| p.0), "feasible first: {first:?}");
    let grazing = cost.iter().filter(|p| !p.0).count();
    assert!(grazing > 0, "by cost: no plan grazes: {cost:?}");
    let mean = |v: &[(bool, f64, f64)], i: usize| {
        v.iter()
            .map(|p| if i == 1 { p.1 } else { p.2 })
            .sum::<f64>()
            / v.len() as f64
    };
    assert!(mean(&cost, 2) < mean(&first, 2), "mean J");
    assert!(mean(&cost, 1) < mean(&first, 1), "mean length");
}

/// With the straight line clear, the shortcut changes the work, not the plan: the straight
/// line is J's global optimum, and the swarm run without the shortcut never beats it.
#[test]
fn the_shortcut_saves_the_swarm_run_not_the_plan() {
    let req = blocked(&[]);
    let on = PlannerCfg::default();
    let off = PlannerCfg {
        shortcut: false,
        ..on.clone()
    };
    for ranking in [Ranking::FeasibleFirst, Ranking::Cost] {
        let mut a = PsoStar::new(
            &PlannerCfg {
                ranking,
                ..on.clone()
            },
            INFLATE_M,
            5.0,
        );
        let mut b = PsoStar::new(
            &PlannerCfg {
                ranking,
                ..off.clone()
            },
            INFLATE_M,
            5.0,
        );
        for seed in 0..5 {
            let pa = a.plan(&req, &mut ChaCha8Rng::seed_from_u64(seed));
            let pb = b.plan(&req, &mut ChaCha8Rng::seed_from_u64(seed));
            assert_eq!(pa.evaluations, 1);
            let swarm = (on.particles * (on.iterations + 1) + 1) as u64;
            assert_eq!(pb.evaluations, swarm, "{ranking:?} seed {seed}");
            assert_eq!(pa.path, pb.path, "{ranking:?} seed {seed}");
            assert_eq!(pa.waypoint, pb.waypoint);
        }
    }
}

/// The commanded acceleration (m/s², gravity removed) of one setpoint towards a goal far off
/// on the diagonal (1, 1, 1), from rest.
fn diagonal_accel(limit: AccelLimit, extra: Vec3) -> Vec3 {
    let vehicle = VehicleCfg::default();
    let cfg = ControlCfg {
        accel_limit: limit,
        ..ControlCfg::default()
    };
    let mut pi = CascadePi::new(&cfg, &vehicle);
    let sp = pi.next_setpoint(
        Vec3::new(0.0, 0.0, 5.0),
        Vec3::zeros(),
        Vec3::new(20.0, 20.0, 25.0),
        Vec3::zeros(),
        extra,
        0.1,
    );
    thrust_axis(sp.roll, sp.pitch, sp.yaw) * (sp.thrust_n / vehicle.mass_kg)
        - Vec3::new(0.0, 0.0, GRAVITY)
}

/// `norm` holds the vector to a_max; `per_axis` holds each axis to ±a_max (the paper's
/// "a_max = ±5 m/s²"), so a diagonal command is up to √3 times larger; the avoidance keeps its
/// priority on each axis.
#[test]
fn the_acceleration_limit_is_a_norm_or_per_axis() {
    let a_max = VehicleCfg::default().max_accel_mps2;
    let norm = diagonal_accel(AccelLimit::Norm, Vec3::zeros());
    assert!((norm.norm() - a_max).abs() < 1e-6, "norm: {norm:?}");
    let per_axis = diagonal_accel(AccelLimit::PerAxis, Vec3::zeros());
    for (axis, a) in per_axis.iter().enumerate() {
        assert!(
            (a - a_max).abs() < 1e-6,
            "per axis, axis {axis}: {per_axis:?}"
        );
    }
    // Avoidance pushing back along x takes its share first on that axis only.
    let pushed = diagonal_accel(AccelLimit::PerAxis, Vec3::new(-2.0, 0.0, 0.0));
    assert!(
        (pushed.x - (-2.0 + (a_max - 2.0))).abs() < 1e-6,
        "{pushed:?}"
    );
    assert!((pushed.y - a_max).abs() < 1e-6, "{pushed:?}");
}
