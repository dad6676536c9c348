//! The sections that tune the agents' algorithms: `[formation]` (with the assignment),
//! `[planner]`, `[avoidance]` and `[control]`.

use serde::{Deserialize, Serialize};

#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum AssignmentKind {
    /// Eq 22: maximise the summed cosines between hunter and vertex directions.
    #[default]
    Hungarian,
    /// Hunter i takes vertex i: a baseline that shows what the assignment buys.
    Index,
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct FormationCfg {
    /// Sphere radius of the encirclement (m).
    pub radius_m: f64,
    /// Algorithm 1's range `a` (m): inside it a hunter holds until all are inside.
    pub gate_range_m: f64,
    /// A hunter is on its vertex when closer than this (m).
    pub capture_tolerance_m: f64,
    /// Capture is declared once the encirclement has held this long (s).
    pub hold_s: f64,
    pub assignment: AssignmentKind,
    /// No vertex or hold point lies lower than this above the floor (m): a target flying low, or
    /// falling, is encircled from above the ground, not from below it.
    pub ground_margin_m: f64,
    /// Until the gate opens, each hunter flies to and waits at its own vertex pushed out to 0.9 ×
    /// `gate_range_m` (beyond the paper, whose Algorithm 1 holds a hunter wherever it crosses
    /// the range: twelve or twenty hunters converging from a ring then wait in each other's
    /// wakes). `false` flies Algorithm 1 literally.
    pub staging: bool,
}

impl Default for FormationCfg {
    fn default() -> Self {
        Self {
            radius_m: 2.0,
            gate_range_m: 4.5,
            capture_tolerance_m: 0.5,
            hold_s: 2.0,
            assignment: AssignmentKind::Hungarian,
            ground_margin_m: 1.0,
            staging: true,
        }
    }
}

impl FormationCfg {
    /// The gate range for a formation of `radius_used_m` (m): a formation grown beyond
    /// `radius_m` (a solid that needs more room to keep its vertices out of each other's wakes)
    /// moves the gate out by as much, so the gate keeps its margin over the vertices and can
    /// open. The coordinator and the hunters both use this.
    pub fn gate_range_for(&self, radius_used_m: f64) -> f64 {
        self.gate_range_m + (radius_used_m - self.radius_m).max(0.0)
    }
}

#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum PlannerKind {
    /// The paper's revised PSO (eqs 1–7, tangent-line rule).
    #[default]
    PsoStar,
    /// Standard PSO (eqs 8–12), for comparison.
    Pso,
    /// Not a planner: the §7.1 baseline (a leader that knows the target, followers with a
    /// fixed-time observer, a potential field, a sliding-mode controller) flies the hunters
    /// instead of the paper's method. Its gains are in `[leader_follower]`.
    LeaderFollower,
}

impl PlannerKind {
    pub const ALL: [PlannerKind; 3] = [Self::PsoStar, Self::Pso, Self::LeaderFollower];

    /// The name in scenario files and on the command line (`planner.kind`).
    pub fn name(self) -> &'static str {
        match self {
            Self::PsoStar => "pso_star",
            Self::Pso => "pso",
            Self::LeaderFollower => "leader_follower",
        }
    }
}

impl std::fmt::Display for PlannerKind {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.name())
    }
}

impl std::str::FromStr for PlannerKind {
    /// The reason, naming the kinds there are.
    type Err = String;

    fn from_str(s: &str) -> Result<Self, Self::Err> {
        Self::ALL
            .into_iter()
            .find(|k| k.name() == s)
            .ok_or_else(|| {
                let names: Vec<&str> = Self::ALL.iter().map(|k| k.name()).collect();
                format!("unknown planner {s:?} (one of {})", names.join(", "))
            })
    }
}

/// PSO*/PSO parameters. The paper leaves them open; these values plan a 20 m path around a
/// blocking cylinder reliably in well under a millisecond (see the `pso` criterion bench).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct PlannerCfg {
    pub kind: PlannerKind,
    /// Particle sets (candidate paths).
    pub particles: usize,
    pub iterations: usize,
    /// n_inter of eq 1 (the paper gives none). Four, though no count measurably beats another
    /// in a hunt. Single plans point both ways: PSO*'s collision-free share in
    /// `cargo bench -p swarmhunt-agents --bench pso -- --list` is 0.695 / 0.540 / 0.350 /
    /// 0.910 / 0.985 for n_inter 1–5 on its 5-cylinder layout and 1.000 / 0.835 / 0.575 /
    /// 0.465 / 0.250 on its 20-cylinder one (two layouts, 200 seeds). Whole hunts, seeds 1–60 of each family with
    /// `[planner] n_inter = N` appended to its file (`swarmhunt batch FILE --seeds 60`), n_inter
    /// 1 / 2 / 4: `clutter-static` 60 / 60 / 60 successes, `clutter-dense` 60 / 60 / 60,
    /// `clutter-move05` 59 / 59 / 59 (3 and 5 alike on these three, within one seed),
    /// `clutter-move08` 59 / 57 / 59, `clutter-fence` 60 / 60 / 60. An earlier build's 2 → 4
    /// gains (59 → 60, 57 → 59, 52 → 53 on the first three) do not reproduce: later fixes made
    /// those families easier for every count. Four stays: nothing does better, and the other
    /// defaults were tuned with it.
    pub n_inter: usize,
    /// ω of eq 4 (PSO*); standard PSO ramps from `inertia_start` to `inertia_end` (eq 10).
    pub inertia: f64,
    pub inertia_start: f64,
    pub inertia_end: f64,
    pub c1: f64,
    pub c2: f64,
    /// β of eq 6: weight of the violation cost against the length.
    pub beta: f64,
    /// n_l of eq 7: line segments the spline is cut into.
    pub segments: usize,
    /// Obstacles are inflated by the body radius plus this margin (m).
    pub margin_m: f64,
    /// Cruise speed along the plan (m/s): the next waypoint is this far ahead per second of lookahead.
    pub cruise_speed_mps: f64,
    /// The waypoint handed to the controller lies `cruise_speed_mps * lookahead_s` along the plan.
    pub lookahead_s: f64,
    /// Apply the tangent-line rule of Fig. 5–6.
    pub tangent_rule: bool,
    /// Moving obstacles are planned around, and goals kept out of, the volume they sweep in
    /// this many seconds (beyond the paper, which plans against obstacles where they are). Two
    /// seconds cover a hunter's braking time at cruise speed several times over and let a
    /// holding hunter step aside before a cylinder walking at 0.8 m/s reaches it.
    pub obstacle_horizon_s: f64,
    /// How pbest and gbest rank candidates (both planners). `feasible_first`: a collision-free
    /// path beats any colliding one, then the lower cost wins; `cost`: the cost alone (eq 6 for
    /// PSO*, eq 11 for standard PSO), the paper's literal rule, under which a path that grazes
    /// an obstacle by millimetres can win by a shorter length (β·C_vio is tiny at the surface).
    pub ranking: Ranking,
    /// A clear straight line start→goal is returned without running the swarm (not in the
    /// paper; both planners). For PSO* it is the global optimum of J then (shortest L,
    /// C_vio = 0), so the plan is the same either way; off, the swarm runs anyway and spends its
    /// time and its random draws (later plans then differ).
    pub shortcut: bool,
    /// When a hunter plans anew (beyond the paper, which plans every control period; see
    /// docs/deviations.md). `every_tick`: every period; `when_needed`: a collision-free plan is
    /// flown on until the goal moves `replan_shift_m` from where it ends, the hunter strays
    /// `replan_shift_m` off it, or what is left of it is no longer clear of the obstacles as
    /// sensed (`agents/src/planner/kept.rs`). `when_needed` makes about half the plans, and
    /// 100 seeds each of `clutter-move08`, `team-12`, `team-20` and `evader-walkers` (and
    /// held-out seeds 1001–1100 of the last) succeed as often as with `every_tick` (the issue-32
    /// note in docs has the table).
    pub replan: Replan,
    /// See `replan` (m).
    pub replan_shift_m: f64,
}

/// When a hunter plans anew (`planner.replan`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Replan {
    /// Every control period, as the paper.
    EveryTick,
    /// When the goal has moved, the hunter strayed, or the path is no longer clear.
    #[default]
    WhenNeeded,
}

/// How a planner compares two candidate paths (`planner.ranking`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Ranking {
    /// Collision-free first, then by cost.
    #[default]
    FeasibleFirst,
    /// By cost alone (eq 6 / eq 11).
    Cost,
}

impl Default for PlannerCfg {
    fn default() -> Self {
        Self {
            kind: PlannerKind::PsoStar,
            particles: 24,
            iterations: 25,
            n_inter: 4,
            inertia: 0.6,
            inertia_start: 0.9,
            inertia_end: 0.4,
            c1: 1.5,
            c2: 1.5,
            beta: 60.0,
            segments: 24,
            margin_m: 0.35,
            cruise_speed_mps: 1.5,
            lookahead_s: 1.0,
            tangent_rule: true,
            obstacle_horizon_s: 2.0,
            ranking: Ranking::FeasibleFirst,
            shortcut: true,
            replan: Replan::WhenNeeded,
            replan_shift_m: 0.5,
        }
    }
}

/// Flocking avoidance (eqs 13–21) inside the cylinder around each hunter. `h_sens_m` follows
/// from the jet downwash model: below it a hovering neighbour's wake stays under
/// `downwash.tolerance_mps2` (a test in `world::downwash` holds the two together). `r_sens_m`
/// is 1.5 m, not the 0.9 m that bounds a *hovering* neighbour's wake: a neighbour that climbs or
/// brakes thrusts harder and its jet widens further down (3·r_half is 1.2 m at 2 m below, 1.5 m
/// at 3 m), and hunters hold their vertices only to within the capture tolerance. Measured over
/// 60 seeds each of `clutter-move05`, `clutter-move08`, `target-fast`, `team-6`, `team-8`:
/// 266 / 273 / 287 / 298 / 293 successes of 300 at 0.9 / 1.1 / 1.3 / 1.5 / 1.7 m, and 20 seeds of
/// `team-20` went from 5 to 20 successes (0.9 → 1.5).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct AvoidanceCfg {
    pub enabled: bool,
    /// Radial half-width of the cylinder (m).
    pub r_sens_m: f64,
    /// Axial half-height of the cylinder (m).
    pub h_sens_m: f64,
    /// a1 of eq 14: repulsion gain (m/s²).
    pub a1: f64,
    /// a2 of eq 19: velocity-consensus gain (1/s).
    pub a2: f64,
    /// r_bet, h_bet of eqs 17–18: where the bump starts falling. h_bet = 0.6, not 0.3: the jet
    /// wake still exceeds the tolerance 2.4 m below a drone (0.66 of h_sens), and with 0.3 the
    /// vertical bump had faded to a fifth there; on 20 seeds of the 0.3 m/s moving-clutter
    /// family 0.6 took the success rate from 19/20 to 20/20 (exposure was the only failure).
    pub r_bet: f64,
    pub h_bet: f64,
    /// ε of the σ-norm (eq 21).
    pub epsilon: f64,
    /// Repulsion gain from obstacles (m/s²) and the gap between body and obstacle surface (m)
    /// inside which it acts.
    pub obstacle_gain: f64,
    pub obstacle_range_m: f64,
    /// Cap on the avoidance acceleration (m/s²).
    pub max_accel_mps2: f64,
    /// Beyond the paper: dodge walking obstacles (`swarmhunt_shared::dodge`). A hunter whose
    /// meant motion would touch an obstacle that walks within `dodge_horizon_s` flies instead
    /// the candidate velocity nearest to it that keeps `dodge_margin_m` from everything, until
    /// the meant motion keeps that margin again. 0.25 m and 2 s, from batches: held-out seeds
    /// 101–200 of `clutter-move08` went from 93 % to 100 %; a dodge that also started within a
    /// 0.4 m margin (not only at contact) made hunters dodge for most of a hunt and dropped
    /// `team-8` from 100 % to 94 %.
    pub dodge: bool,
    pub dodge_margin_m: f64,
    pub dodge_horizon_s: f64,
}

impl Default for AvoidanceCfg {
    fn default() -> Self {
        Self {
            enabled: true,
            r_sens_m: 1.5,
            h_sens_m: 3.5,
            a1: 3.0,
            a2: 0.4,
            r_bet: 0.3,
            h_bet: 0.6,
            epsilon: 0.1,
            obstacle_gain: 3.0,
            obstacle_range_m: 0.6,
            max_accel_mps2: 4.0,
            dodge: true,
            dodge_margin_m: 0.25,
            dodge_horizon_s: 2.0,
        }
    }
}

/// Cascade PI gains (eqs 23–28). The outputs of eq 24 are read as accelerations in units of g
/// (pitch and roll in radians, thrust per weight), the reading under which the paper's numbers
/// fly. Kpx and the z gains are the paper's (eqs 26–28). The horizontal Kpv and Kiv are the
/// paper's ×3 (0.08 → 0.24, 0.02 → 0.06): with the paper's own values the inner velocity loop is
/// slower than the outer position loop and a 1 m step overshoots by 35 %, settling into the 5 %
/// band in 11 s; ×3 gives 2–6 % and 1.7–3 s (1 m, (2, 2, −1) and 5 m steps). `profile =
/// "paper"` flies the paper's exact gains (or set `kpv = [0.08, 0.08, 0.3]`, `kiv = [0.02, 0.02,
/// 0.02]`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct ControlCfg {
    pub kpx: [f64; 3],
    pub kpv: [f64; 3],
    pub kiv: [f64; 3],
    /// Anti-windup clamp on ∫e dt (m). The paper has none.
    pub integral_limit: f64,
    /// How the commanded acceleration is held to `vehicle.max_accel_mps2`: `norm` (the vector's
    /// length; the default, so a diagonal move is not √2 or √3 times harder than a straight one)
    /// or `per_axis` (each axis within ±a_max, the paper's §7.2 "a_max = ±5.0 m/s²").
    pub accel_limit: AccelLimit,
}

/// How the controller limits its acceleration (`control.accel_limit`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum AccelLimit {
    #[default]
    Norm,
    PerAxis,
}

impl Default for ControlCfg {
    fn default() -> Self {
        Self {
            kpx: [0.95, 0.95, 1.0],
            kpv: [0.24, 0.24, 0.3],
            kiv: [0.06, 0.06, 0.02],
            integral_limit: 5.0,
            accel_limit: AccelLimit::Norm,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn planner_names_are_the_scenario_files_names() {
        #[derive(Deserialize)]
        struct K {
            kind: PlannerKind,
        }
        for k in PlannerKind::ALL {
            let parsed: K = toml::from_str(&format!("kind = \"{k}\"")).expect("a kind");
            assert_eq!(parsed.kind, k);
            assert_eq!(k.name().parse::<PlannerKind>(), Ok(k));
        }
        let e = "pso*".parse::<PlannerKind>().expect_err("unknown");
        assert_eq!(
            e,
            "unknown planner \"pso*\" (one of pso_star, pso, leader_follower)"
        );
    }
}
