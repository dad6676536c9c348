//! `swarmhunt bench pso`: the paper's Table 1 (§2.3) and Fig. 9 comparison of PSO* against the
//! standard PSO, as whole start→goal trajectories. Reports, never asserts.
//!
//! - PSO* plans the whole path in one optimisation ([`PsoStar`], one `plan` call), with and
//!   without the tangent-line rule of Figs. 5–6 (the rule answers the obstacle at (1, 1) in
//!   closed form, without the swarm).
//! - The standard PSO is stepped ([`Pso::plan_stepped`]): one optimisation per step of at most
//!   V_rmax = `step_m`, no straight-line shortcut, until the goal is reached.
//! - Both use the same [`PlannerCfg`] (particles and iterations per optimisation) and the path of
//!   each is scored by the same check, [`min_clearance`], against the obstacles at their true size
//!   (no inflation: the paper's r_obs is the whole obstacle).
//! - Seeds are interleaved (for each seed the three planners run one after the other, their order
//!   rotated) so that a slow patch of a shared machine hits all of them alike; the numbers are
//!   medians over seeds, and the ratios are standard / PSO* as in the paper.
//!
//! Reading of Table 1's garbled header "x_s = 0, y_s = 0, x_t = 0, y_t = 0": the start is (0, 0)
//! and the goal (x_t, y_t) = (10, 10) (a "0" that lost its "1": the obstacles at (1,1)–(6,6) lie on
//! the diagonal between them, and (6, 6) must be short of the goal). All at one altitude, 5 m,
//! with cylinders 10 m tall, so the problem is planar as in the paper. Fig. 9's layout is not in
//! the text: [`cases`] uses a fixed one of five cylinders, three of them on the straight line.

use std::time::Instant;

use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use serde::Serialize;
use swarmhunt_agents::planner::{
    PlanObstacle, PlanRequest, Planner, Pso, PsoStar, SteppedPath, min_clearance,
};
use swarmhunt_shared::geometry::Vec3;
use swarmhunt_shared::scenario::{PlannerCfg, VehicleCfg};

/// Altitude of start, goal and every path (m).
pub const ALTITUDE_M: f64 = 5.0;
/// The default control period (s), the dt of the default step v_max·dt.
pub const CONTROL_DT_S: f64 = 0.1;
/// The step sweep (m).
pub const SWEEP_M: [f64; 4] = [0.1, 0.25, 0.5, 1.0];

/// The default maximum step V_rmax (m): the vehicle's default max speed (5 m/s, the paper's §7
/// V_max) times the default control period (0.1 s).
pub fn default_step_m() -> f64 {
    VehicleCfg::default().max_speed_mps * CONTROL_DT_S
}

/// One comparison: obstacles between start (0, 0) and goal (10, 10), and the paper's ratios.
#[derive(Debug, Clone, Serialize)]
pub struct Case {
    pub name: String,
    /// (x, y, radius) of each cylinder (m).
    pub obstacles: Vec<[f64; 3]>,
    pub paper_length_ratio: f64,
    pub paper_wall_time_ratio: f64,
}

/// Table 1's four single-obstacle rows, then the multi-obstacle case of Fig. 9.
pub fn cases() -> Vec<Case> {
    let single = |xy: f64, l: f64, t: f64| Case {
        name: format!("obs ({xy},{xy})"),
        obstacles: vec![[xy, xy, 1.0]],
        paper_length_ratio: l,
        paper_wall_time_ratio: t,
    };
    vec![
        single(1.0, 1.0, 45.9),
        single(2.0, 0.98, 74.9),
        single(3.0, 0.98, 45.0),
        single(6.0, 0.96, 133.6),
        Case {
            name: "fig9 multi".into(),
            obstacles: vec![
                [2.5, 2.0, 0.8],
                [3.0, 5.5, 0.6],
                [4.5, 5.5, 1.0],
                [6.0, 3.5, 0.7],
                [7.5, 7.0, 0.9],
            ],
            paper_length_ratio: 0.97,
            paper_wall_time_ratio: 157.3,
        },
    ]
}

/// What one planner did on one case: medians over the seeds.
#[derive(Debug, Clone, Serialize)]
pub struct PlannerStats {
    pub length_m_median: f64,
    pub wall_us_median: f64,
    /// Share of seeds whose whole path reached the goal without cutting an obstacle.
    pub collision_free_rate: f64,
    pub reached_rate: f64,
    /// Steps of the path (1 for PSO*'s single optimisation).
    pub steps_median: f64,
    /// Steps that ran the swarm.
    pub optimisations_median: f64,
    pub evaluations_median: f64,
}

/// One case at one step.
#[derive(Debug, Clone, Serialize)]
pub struct CaseRow {
    pub case: Case,
    pub step_m: f64,
    pub seeds: usize,
    pub pso_star: PlannerStats,
    pub pso_star_no_tangent: PlannerStats,
    pub standard: PlannerStats,
    /// Standard / PSO* (with the tangent rule) of the median lengths and wall times.
    pub length_ratio: f64,
    pub wall_time_ratio: f64,
    /// The same against PSO* without the tangent rule.
    pub length_ratio_no_tangent: f64,
    pub wall_time_ratio_no_tangent: f64,
}

/// What `bench pso` reports.
#[derive(Debug, Clone, Serialize)]
pub struct PsoBench {
    pub start: [f64; 3],
    pub goal: [f64; 3],
    pub particles: usize,
    pub iterations: usize,
    pub n_inter: usize,
    pub step_m: f64,
    pub seeds: usize,
    pub reading: String,
    /// Every case at `step_m`.
    pub rows: Vec<CaseRow>,
    /// Every case at each step of the sweep.
    pub sweep: Vec<CaseRow>,
}

pub const READING: &str = "Table 1 header read as start (0,0), goal (10,10); one altitude (5 m), \
cylinders 10 m tall, no inflation; Fig. 9 layout assumed (not in the text); PSO* one optimisation \
per path, standard PSO one per step of at most step_m, no straight-line shortcut; same particles \
and iterations per optimisation; ratios are standard / PSO* of medians over seeds";

fn start() -> Vec3 {
    Vec3::new(0.0, 0.0, ALTITUDE_M)
}

fn goal() -> Vec3 {
    Vec3::new(10.0, 10.0, ALTITUDE_M)
}

fn obstacles(case: &Case) -> Vec<PlanObstacle> {
    case.obstacles
        .iter()
        .map(|&[x, y, r]| PlanObstacle::Cylinder {
            center: Vec3::new(x, y, 0.0),
            radius: r,
            height: 10.0,
        })
        .collect()
}

fn request(obstacles: &[PlanObstacle]) -> PlanRequest<'_> {
    PlanRequest {
        start: start(),
        goal: goal(),
        obstacles,
        bounds_min: Vec3::new(-5.0, -5.0, 0.0),
        bounds_max: Vec3::new(15.0, 15.0, 12.0),
    }
}

/// One seed's whole path.
#[derive(Debug, Clone, Copy)]
struct Sample {
    length: f64,
    wall_us: f64,
    free: bool,
    reached: bool,
    steps: f64,
    optimisations: f64,
    evaluations: f64,
}

fn median(mut v: Vec<f64>) -> f64 {
    v.retain(|x| x.is_finite());
    if v.is_empty() {
        return f64::NAN;
    }
    v.sort_by(f64::total_cmp);
    let n = v.len();
    if n % 2 == 1 {
        v[n / 2]
    } else {
        0.5 * (v[n / 2 - 1] + v[n / 2])
    }
}

fn stats(samples: &[Sample]) -> PlannerStats {
    let col = |f: fn(&Sample) -> f64| median(samples.iter().map(f).collect());
    let rate = |f: fn(&Sample) -> bool| {
        samples.iter().filter(|s| f(s)).count() as f64 / samples.len().max(1) as f64
    };
    PlannerStats {
        length_m_median: col(|s| s.length),
        wall_us_median: col(|s| s.wall_us),
        collision_free_rate: rate(|s| s.free),
        reached_rate: rate(|s| s.reached),
        steps_median: col(|s| s.steps),
        optimisations_median: col(|s| s.optimisations),
        evaluations_median: col(|s| s.evaluations),
    }
}

/// Is the whole path clear of every obstacle (at its true size) and does it end at the goal?
fn score_path(path: &[Vec3], obs: &[PlanObstacle]) -> (bool, bool) {
    let reached = path.last().is_some_and(|p| (p - goal()).norm() < 1e-9);
    (reached && min_clearance(path, obs, 0.0) >= -1e-9, reached)
}

fn star_sample(planner: &mut PsoStar, req: &PlanRequest<'_>, seed: u64) -> Sample {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let t = Instant::now();
    let plan = planner.plan(req, &mut rng);
    let wall_us = t.elapsed().as_secs_f64() * 1e6;
    let (free, reached) = score_path(&plan.path, req.obstacles);
    Sample {
        length: plan.length,
        wall_us,
        free,
        reached,
        steps: 1.0,
        optimisations: if plan.evaluations > 1 { 1.0 } else { 0.0 },
        evaluations: plan.evaluations as f64,
    }
}

fn stepped_sample(planner: &mut Pso, req: &PlanRequest<'_>, seed: u64) -> Sample {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let dist = (req.goal - req.start).norm();
    let max_steps = (20.0 * dist / planner.step_m()).ceil() as usize + 100;
    let t = Instant::now();
    let out: SteppedPath = planner.plan_stepped(req, &mut rng, max_steps);
    let wall_us = t.elapsed().as_secs_f64() * 1e6;
    let (free, reached) = score_path(&out.path, req.obstacles);
    Sample {
        length: out.length,
        wall_us,
        free,
        reached,
        steps: out.steps as f64,
        optimisations: out.optimisations as f64,
        evaluations: out.evaluations as f64,
    }
}

/// Every planner on `case` with the standard PSO's step `step_m`, seeds 0..seeds interleaved.
pub fn run_case(case: &Case, cfg: &PlannerCfg, step_m: f64, seeds: usize) -> CaseRow {
    let obs = obstacles(case);
    let req = request(&obs);
    let max_speed = VehicleCfg::default().max_speed_mps;
    let with_rule = PlannerCfg {
        tangent_rule: true,
        ..cfg.clone()
    };
    let without_rule = PlannerCfg {
        tangent_rule: false,
        ..cfg.clone()
    };
    let mut star = PsoStar::new(&with_rule, 0.0, max_speed);
    let mut star_nt = PsoStar::new(&without_rule, 0.0, max_speed);
    let mut standard = Pso::new(cfg, 0.0, max_speed)
        .with_step_m(step_m)
        .with_shortcut(false);
    let (mut a, mut b, mut c) = (Vec::new(), Vec::new(), Vec::new());
    for seed in 0..seeds as u64 {
        for k in 0..3 {
            match (k + seed) % 3 {
                0 => a.push(star_sample(&mut star, &req, seed)),
                1 => b.push(star_sample(&mut star_nt, &req, seed)),
                _ => c.push(stepped_sample(&mut standard, &req, seed)),
            }
        }
    }
    let (a, b, c) = (stats(&a), stats(&b), stats(&c));
    CaseRow {
        case: case.clone(),
        step_m,
        seeds,
        length_ratio: c.length_m_median / a.length_m_median,
        wall_time_ratio: c.wall_us_median / a.wall_us_median,
        length_ratio_no_tangent: c.length_m_median / b.length_m_median,
        wall_time_ratio_no_tangent: c.wall_us_median / b.wall_us_median,
        pso_star: a,
        pso_star_no_tangent: b,
        standard: c,
    }
}

/// The whole bench: every case at `step_m`, then every case at each step of `sweep_m`.
pub fn run(cfg: &PlannerCfg, step_m: f64, sweep_m: &[f64], seeds: usize) -> PsoBench {
    let all = cases();
    let rows = all
        .iter()
        .map(|c| run_case(c, cfg, step_m, seeds))
        .collect();
    let sweep = sweep_m
        .iter()
        .flat_map(|&s| all.iter().map(move |c| (s, c)))
        .map(|(s, c)| run_case(c, cfg, s, seeds))
        .collect();
    let p = |v: Vec3| [v.x, v.y, v.z];
    PsoBench {
        start: p(start()),
        goal: p(goal()),
        particles: cfg.particles,
        iterations: cfg.iterations,
        n_inter: cfg.n_inter,
        step_m,
        seeds,
        reading: READING.into(),
        rows,
        sweep,
    }
}

/// Table 1 in the paper's layout (ratios standard / PSO*, PSO* = 1), the raw medians beside.
pub fn table(b: &PsoBench) -> String {
    let mut s = format!(
        "Table 1 / Fig. 9: start (0,0), goal (10,10) at {ALTITUDE_M} m; {} particles × {} iterations per optimisation; \
         standard PSO stepped, V_rmax = {} m; medians over {} seeds\n",
        b.particles, b.iterations, b.step_m, b.seeds
    );
    s.push_str(&format!(
        "{:<11} | {:>6} {:>6} {:>6} | {:>6} {:>7} {:>7} | {:>7} {:>7} {:>7} | {:>9} {:>9} {:>9} | {:>5} {:>5} {:>5} | {:>6}\n",
        "case", "L pap", "L std", "L nt", "t pap", "t std", "t nt",
        "L* m", "Lnt m", "Lstd m", "µs PSO*", "µs nt", "µs std", "free*", "fr nt", "f std", "steps"
    ));
    for r in &b.rows {
        s.push_str(&row_line(r));
    }
    s.push_str(
        "L/t pap: the paper's standard/PSO* ratios; L/t std: standard / PSO* with the tangent rule; \
         nt: standard / PSO* without it; free: collision-free share\n",
    );
    s
}

fn row_line(r: &CaseRow) -> String {
    format!(
        "{:<11} | {:>6.2} {:>6.3} {:>6.3} | {:>6.1} {:>7.1} {:>7.1} | {:>7.3} {:>7.3} {:>7.3} | {:>9.1} {:>9.1} {:>9.1} | {:>5.2} {:>5.2} {:>5.2} | {:>6.0}\n",
        r.case.name,
        r.case.paper_length_ratio,
        r.length_ratio,
        r.length_ratio_no_tangent,
        r.case.paper_wall_time_ratio,
        r.wall_time_ratio,
        r.wall_time_ratio_no_tangent,
        r.pso_star.length_m_median,
        r.pso_star_no_tangent.length_m_median,
        r.standard.length_m_median,
        r.pso_star.wall_us_median,
        r.pso_star_no_tangent.wall_us_median,
        r.standard.wall_us_median,
        r.pso_star.collision_free_rate,
        r.pso_star_no_tangent.collision_free_rate,
        r.standard.collision_free_rate,
        r.standard.steps_median,
    )
}

/// The step sweep: the same columns, one block per step.
pub fn sweep_table(b: &PsoBench) -> String {
    let mut s = String::from("Step sweep (standard PSO's V_rmax)\n");
    s.push_str(&format!(
        "{:>6} {:<11} | {:>6} {:>6} | {:>7} {:>7} | {:>7} {:>9} | {:>5} {:>6} {:>6}\n",
        "step m",
        "case",
        "L std",
        "L nt",
        "t std",
        "t nt",
        "Lstd m",
        "µs std",
        "f std",
        "steps",
        "optim"
    ));
    for r in &b.sweep {
        s.push_str(&format!(
            "{:>6.2} {:<11} | {:>6.3} {:>6.3} | {:>7.1} {:>7.1} | {:>7.3} {:>9.1} | {:>5.2} {:>6.0} {:>6.0}\n",
            r.step_m,
            r.case.name,
            r.length_ratio,
            r.length_ratio_no_tangent,
            r.wall_time_ratio,
            r.wall_time_ratio_no_tangent,
            r.standard.length_m_median,
            r.standard.wall_us_median,
            r.standard.collision_free_rate,
            r.standard.steps_median,
            r.standard.optimisations_median,
        ));
    }
    s
}

#[cfg(test)]
mod tests {
    use super::*;

    /// PSO* plans the whole path of each Table 1 case in one optimisation, clear of the obstacle
    /// for most seeds, without the tangent rule (the swarm itself) and with it.
    #[test]
    fn pso_star_whole_path_is_collision_free_on_table1_for_most_seeds() {
        for tangent_rule in [false, true] {
            let cfg = PlannerCfg {
                tangent_rule,
                ..PlannerCfg::default()
            };
            let mut star = PsoStar::new(&cfg, 0.0, 5.0);
            for case in cases().iter().take(4) {
                let obs = obstacles(case);
                let req = request(&obs);
                let free = (0..30)
                    .filter(|&seed| star_sample(&mut star, &req, seed).free)
                    .count();
                assert!(
                    free >= 24,
                    "{} (tangent rule {tangent_rule}): {free}/30",
                    case.name
                );
            }
        }
    }

    #[test]
    fn bench_json_has_the_fields() {
        let b = run(&PlannerCfg::default(), 1.0, &[1.0], 2);
        let doc = serde_json::to_value(&b).expect("serialises");
        for key in [
            "start",
            "goal",
            "particles",
            "iterations",
            "step_m",
            "seeds",
            "reading",
        ] {
            assert!(doc.get(key).is_some(), "{key}");
        }
        let rows = doc["rows"].as_array().expect("rows");
        assert_eq!(rows.len(), 5);
        assert_eq!(doc["sweep"].as_array().map(Vec::len), Some(5));
        for row in rows
            .iter()
            .chain(doc["sweep"].as_array().into_iter().flatten())
        {
            for key in [
                "length_ratio",
                "wall_time_ratio",
                "length_ratio_no_tangent",
                "wall_time_ratio_no_tangent",
                "step_m",
            ] {
                assert!(row[key].is_number(), "{key}: {row}");
            }
            for key in ["paper_length_ratio", "paper_wall_time_ratio", "obstacles"] {
                assert!(!row["case"][key].is_null(), "{key}");
            }
            for planner in ["pso_star", "pso_star_no_tangent", "standard"] {
                for key in [
                    "length_m_median",
                    "wall_us_median",
                    "collision_free_rate",
                    "reached_rate",
                    "steps_median",
                    "optimisations_median",
                    "evaluations_median",
                ] {
                    assert!(row[planner][key].is_number(), "{planner}.{key}: {row}");
                }
            }
            // The standard PSO took steps of at most 1 m: at least 14 of them for 14.1 m.
            assert!(row["standard"]["steps_median"].as_f64() >= Some(14.0));
            assert_eq!(row["pso_star"]["steps_median"].as_f64(), Some(1.0));
        }
    }
}
