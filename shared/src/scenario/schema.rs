//! The scenario file (SPEC §8): every key, its default and its unit.
//!
//! Only `name`, `hunters` and `target` are required; everything else has a default chosen to
//! work with the default vehicle. Where the paper leaves a number open the default says why.

use serde::{Deserialize, Serialize};

pub use super::randomise::{Randomise, Spread};

/// Capacity of every fixed-size message: the most hunters a run can have.
pub const MAX_HUNTERS: usize = 32;
/// Capacity of the sensed-obstacle list in an observation.
pub const MAX_SENSED_OBSTACLES: usize = 64;

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Scenario {
    pub name: String,
    #[serde(default = "defaults::seed")]
    pub seed: u64,
    #[serde(default = "defaults::duration_s")]
    pub duration_s: f64,
    #[serde(default = "defaults::control_dt_s")]
    pub control_dt_s: f64,
    #[serde(default = "defaults::physics_dt_s")]
    pub physics_dt_s: f64,
    #[serde(default)]
    pub mode: Mode,
    #[serde(default)]
    pub bounds: Bounds,
    pub hunters: Vec<HunterSpec>,
    pub target: TargetSpec,
    #[serde(default)]
    pub obstacles: Vec<ObstacleSpec>,
    /// Obstacles placed at seeded random spots; resolving a scenario turns them into `obstacles`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub random_obstacles: Option<RandomObstacles>,
    /// What varies per seed besides the obstacles; resolving applies it and drops it.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub randomise: Option<Randomise>,
    #[serde(default)]
    pub formation: FormationCfg,
    #[serde(default)]
    pub planner: PlannerCfg,
    #[serde(default)]
    pub avoidance: AvoidanceCfg,
    #[serde(default)]
    pub control: ControlCfg,
    #[serde(default)]
    pub downwash: DownwashCfg,
    #[serde(default)]
    pub sensing: SensingCfg,
    #[serde(default)]
    pub vehicle: VehicleCfg,
    #[serde(default)]
    pub failsafe: FailsafeCfg,
    #[serde(default)]
    pub faults: Vec<FaultSpec>,
}

#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Mode {
    /// The world waits for every live agent each tick: deterministic.
    #[default]
    Lockstep,
    /// The world is paced by the wall clock; late commands act late.
    Realtime,
}

#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Bounds {
    pub min: [f64; 3],
    pub max: [f64; 3],
}

impl Default for Bounds {
    fn default() -> Self {
        Self {
            min: [-10.0, -10.0, 0.0],
            max: [10.0, 10.0, 12.0],
        }
    }
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct HunterSpec {
    /// Start position (m); the table's index is the hunter's id.
    pub start: [f64; 3],
    /// For tests and demos of the latency figures: the hunter's process spends this much extra
    /// wall time in its planning stage each tick (ms). It changes no result, only timing.
    #[serde(default, skip_serializing_if = "defaults::is_zero")]
    pub compute_delay_ms: f64,
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TargetSpec {
    pub start: [f64; 3],
    #[serde(default)]
    pub behaviour: Behaviour,
}

/// How the target flies. In TOML a table with `kind` and that kind's keys.
#[derive(Debug, Clone, PartialEq, Default, Serialize)]
#[serde(tag = "kind", rename_all = "snake_case")]
pub enum Behaviour {
    #[default]
    Hover,
    Circle(CircleSpec),
    Waypoints(WaypointsSpec),
    /// Flee the nearest hunters at up to `speed_mps`, inside the bounds, around obstacles.
    Evade(EvadeSpec),
}

impl Behaviour {
    /// The behaviour's speed (m/s); `None` for hover.
    pub fn speed_mps(&self) -> Option<f64> {
        match self {
            Behaviour::Hover => None,
            Behaviour::Circle(c) => Some(c.speed_mps),
            Behaviour::Waypoints(w) => Some(w.speed_mps),
            Behaviour::Evade(e) => Some(e.speed_mps),
        }
    }
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct CircleSpec {
    pub center: [f64; 3],
    pub radius_m: f64,
    pub speed_mps: f64,
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct WaypointsSpec {
    pub points: Vec<[f64; 3]>,
    pub speed_mps: f64,
    #[serde(default = "defaults::yes", rename = "loop")]
    pub looped: bool,
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct EvadeSpec {
    pub speed_mps: f64,
    /// Hunters farther than this are ignored (m).
    #[serde(default = "defaults::evade_range_m")]
    pub range_m: f64,
    /// It keeps this far from the bounds (m), pushed back ever harder closer in. A target in a
    /// corner cannot be encircled at all; give a large team (a big formation) room.
    #[serde(default = "defaults::evade_margin_m")]
    pub margin_m: f64,
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct EmptySpec {}

/// An obstacle. In TOML a table with `kind` and that kind's keys.
#[derive(Debug, Clone, PartialEq, Serialize)]
#[serde(tag = "kind", rename_all = "snake_case")]
pub enum ObstacleSpec {
    /// A vertical cylinder standing on the ground.
    Cylinder(CylinderSpec),
    Sphere(SphereSpec),
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct CylinderSpec {
    /// xy of the axis (m).
    pub center: [f64; 2],
    pub radius_m: f64,
    pub height_m: f64,
    /// Non-zero = moving (horizontally; it stays on the ground), bouncing off the bounds.
    #[serde(default)]
    pub velocity: [f64; 3],
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SphereSpec {
    pub center: [f64; 3],
    pub radius_m: f64,
    #[serde(default)]
    pub velocity: [f64; 3],
}

/// Deserialises a `kind`-tagged table so that errors inside it keep their key path.
///
/// serde's derived internally tagged enums buffer the table first and so lose the path below
/// it ("obstacles[0]: invalid type" instead of "obstacles[0].radius_m: ..."). Here the table is
/// read, `kind` taken out, and the rest deserialised with `serde_path_to_error`; the inner path
/// travels out in the message as "at `<path>`: ", which `scenario::parse` folds into the key.
fn tagged<'de, D, T>(
    d: D,
    kinds: &[&str],
    build: impl FnOnce(&str, toml::Value) -> Result<T, String>,
) -> Result<T, D::Error>
where
    D: serde::Deserializer<'de>,
{
    use serde::de::Error;
    let mut table = toml::Table::deserialize(d)?;
    let kind = match table.remove("kind") {
        Some(toml::Value::String(k)) => k,
        Some(other) => {
            return Err(D::Error::custom(format!(
                "at `kind`: expected a string, got {}",
                other.type_str()
            )));
        }
        None => return Err(D::Error::missing_field("kind")),
    };
    if !kinds.contains(&kind.as_str()) {
        return Err(D::Error::custom(format!(
            "at `kind`: unknown variant `{kind}`, expected one of {}",
            kinds.join(", ")
        )));
    }
    build(&kind, toml::Value::Table(table)).map_err(D::Error::custom)
}

/// `T` from `value`, with a failing field's path in the message.
fn fields<T: serde::de::DeserializeOwned>(value: toml::Value) -> Result<T, String> {
    serde_path_to_error::deserialize(value).map_err(|e| {
        let path = e.path().to_string();
        let msg = e.inner().message().to_string();
        let field = ["missing field `", "unknown field `"]
            .iter()
            .find_map(|p| msg.strip_prefix(p))
            .and_then(|r| r.split('`').next())
            .map(str::to_string);
        match (path.as_str(), field) {
            (".", Some(f)) => format!("at `{f}`: {msg}"),
            (".", None) => msg,
            (p, _) => format!("at `{p}`: {msg}"),
        }
    })
}

impl<'de> Deserialize<'de> for Behaviour {
    fn deserialize<D: serde::Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        tagged(
            d,
            &["hover", "circle", "waypoints", "evade"],
            |kind, rest| {
                Ok(match kind {
                    "hover" => {
                        let EmptySpec {} = fields(rest)?;
                        Behaviour::Hover
                    }
                    "circle" => Behaviour::Circle(fields(rest)?),
                    "waypoints" => Behaviour::Waypoints(fields(rest)?),
                    _ => Behaviour::Evade(fields(rest)?),
                })
            },
        )
    }
}

impl<'de> Deserialize<'de> for ObstacleSpec {
    fn deserialize<D: serde::Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        tagged(d, &["cylinder", "sphere"], |kind, rest| {
            Ok(match kind {
                "cylinder" => ObstacleSpec::Cylinder(fields(rest)?),
                _ => ObstacleSpec::Sphere(fields(rest)?),
            })
        })
    }
}

#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum ObstacleKind {
    Cylinder,
    Sphere,
    /// Each obstacle a cylinder or a sphere, half and half at random.
    Mixed,
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RandomObstacles {
    /// How many; a range `[lo, hi]` draws the count per seed (so do the other ranges, per
    /// obstacle).
    pub count: Spread<usize>,
    pub kind: ObstacleKind,
    pub radius_m: Spread<f64>,
    /// Cylinders only.
    #[serde(default = "defaults::random_height_m")]
    pub height_m: Spread<f64>,
    /// Every obstacle moves at this speed in a seeded random horizontal direction.
    #[serde(default = "defaults::still")]
    pub speed_mps: Spread<f64>,
    /// Keep this far (horizontally, m) from every start and every target waypoint.
    #[serde(default = "defaults::random_clearance_m")]
    pub clearance_m: f64,
}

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
    /// n_inter of eq 1. Four, from measurements: the `pso` bench's collision-free share is
    /// 0.54 / 0.35 / 0.91 with 2 / 3 / 4 on its 5-cylinder layout and 0.83 / 0.57 / 0.47 on its
    /// 20-cylinder one (two layouts only, so weak evidence either way); whole hunts decide it:
    /// over 60 seeds each, 2 → 4 took `clutter-static` from 59 to 60 successes, `clutter-dense`
    /// from 57 to 59 and `clutter-move05` from 52 to 53 (a hunter trapped in a pocket between
    /// cylinders and the bounds finds the way out with more waypoints to bend the path).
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
        }
    }
}

/// Cascade PI gains (eqs 23–28). The outputs of eq 24 are read as accelerations in units of g
/// (pitch and roll in radians, thrust per weight), the reading under which the paper's numbers
/// fly. Kpx and the z gains are the paper's (eqs 26–28). The horizontal Kpv and Kiv are the
/// paper's ×3 (0.08 → 0.24, 0.02 → 0.06): with the paper's own values the inner velocity loop is
/// slower than the outer position loop and a 1 m step overshoots by 35 %, settling in 15 s;
/// ×3 gives 2–6 % and about 2–4 s. Set `kpv = [0.08, 0.08, 0.3]`, `kiv = [0.02, 0.02, 0.02]`
/// to fly the paper's exact gains.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct ControlCfg {
    pub kpx: [f64; 3],
    pub kpv: [f64; 3],
    pub kiv: [f64; 3],
    /// Anti-windup clamp on ∫e dt (m).
    pub integral_limit: f64,
}

impl Default for ControlCfg {
    fn default() -> Self {
        Self {
            kpx: [0.95, 0.95, 1.0],
            kpv: [0.24, 0.24, 0.3],
            kiv: [0.06, 0.06, 0.02],
            integral_limit: 5.0,
        }
    }
}

#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum DownwashModel {
    /// Turbulent round jet with lift loss (SPEC §4).
    #[default]
    Jet,
    /// Gaussian with inverse-square amplitude, 1.53 kg calibration.
    Empirical,
    Off,
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct DownwashCfg {
    pub model: DownwashModel,
    /// A hunter is "exposed" while the downwash on it exceeds this (m/s²).
    pub tolerance_mps2: f64,
}

impl Default for DownwashCfg {
    fn default() -> Self {
        Self {
            model: DownwashModel::Jet,
            tolerance_mps2: 1.0,
        }
    }
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct SensingCfg {
    /// Obstacles, UAVs and the target closer than this are sensed (m).
    pub range_m: f64,
    /// Standard deviation of the position noise on every sensed position (m).
    pub noise_m: f64,
    /// Standard deviation of the velocity noise (m/s).
    pub velocity_noise_mps: f64,
    /// Weight of a new measurement in the hunter's filter (1 = no filtering).
    pub filter_gain: f64,
}

impl Default for SensingCfg {
    fn default() -> Self {
        Self {
            range_m: 8.0,
            noise_m: 0.0,
            velocity_noise_mps: 0.0,
            filter_gain: 0.6,
        }
    }
}

/// The default vehicle is a 450 mm class quadrotor (SPEC §4).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct VehicleCfg {
    pub mass_kg: f64,
    pub rotors: u32,
    pub rotor_radius_m: f64,
    /// Motor-to-motor distance, the length scale l of the jet model (m).
    pub motor_distance_m: f64,
    pub body_radius_m: f64,
    /// Maximum thrust as a multiple of the weight.
    pub max_thrust_ratio: f64,
    pub max_tilt_deg: f64,
    /// Time constant of the attitude inner loop (s).
    pub attitude_tau_s: f64,
    pub max_speed_mps: f64,
    pub max_accel_mps2: f64,
    /// Linear drag coefficient (N·s/m).
    pub drag_coeff: f64,
}

impl Default for VehicleCfg {
    fn default() -> Self {
        Self {
            mass_kg: 1.5,
            rotors: 4,
            rotor_radius_m: 0.127,
            motor_distance_m: 0.32,
            body_radius_m: 0.25,
            max_thrust_ratio: 2.0,
            max_tilt_deg: 35.0,
            attitude_tau_s: 0.1,
            max_speed_mps: 5.0,
            max_accel_mps2: 5.0,
            drag_coeff: 0.1,
        }
    }
}

/// What the world does with a drone whose controller has gone silent.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct FailsafeCfg {
    /// Control periods without a command before the drone is taken over.
    pub silent_ticks: u32,
    /// Hover this long (s), then descend.
    pub hover_s: f64,
    pub descend_mps: f64,
}

impl Default for FailsafeCfg {
    fn default() -> Self {
        Self {
            silent_ticks: 3,
            hover_s: 2.0,
            descend_mps: 0.5,
        }
    }
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct FaultSpec {
    /// `hunter-<i>`, `coordinator` or `world`.
    pub agent: String,
    pub at_s: f64,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub respawn_after_s: Option<f64>,
}

mod defaults {
    pub fn seed() -> u64 {
        1
    }
    pub fn duration_s() -> f64 {
        60.0
    }
    pub fn control_dt_s() -> f64 {
        0.1
    }
    pub fn physics_dt_s() -> f64 {
        0.002
    }
    pub fn yes() -> bool {
        true
    }
    pub fn evade_range_m() -> f64 {
        6.0
    }
    pub fn evade_margin_m() -> f64 {
        2.0
    }
    pub fn random_height_m() -> super::Spread<f64> {
        super::Spread::Fixed(6.0)
    }
    pub fn still() -> super::Spread<f64> {
        super::Spread::Fixed(0.0)
    }
    pub fn random_clearance_m() -> f64 {
        1.5
    }
    pub fn is_zero(v: &f64) -> bool {
        *v == 0.0
    }
}
