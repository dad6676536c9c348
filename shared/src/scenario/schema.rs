//! The scenario file (SPEC §8): every key, its default and its unit.
//!
//! Only `name`, `hunters` and `target` are required; everything else has a default chosen to
//! work with the default vehicle. Where the paper leaves a number open the default says why.

mod leader_follower;
mod physics;
mod tuning;

use serde::{Deserialize, Serialize};

pub use super::profile::{Profile, UnknownProfile};
pub use super::randomise::{Randomise, Spread};
pub use leader_follower::LeaderFollowerCfg;
pub use physics::*;
pub use tuning::*;

/// Capacity of every fixed-size message: the most hunters a run can have.
pub const MAX_HUNTERS: usize = 64;
/// Capacity of the sensed-obstacle list in an observation.
pub const MAX_SENSED_OBSTACLES: usize = 64;

// Limits on settings that are valid but would make a run effectively endless. Each is far above
// what a hunt needs (the built-ins sit orders of magnitude below) and is checked with the rest of
// the scenario, so an absurd file is refused at once with a line naming the key, instead of a
// run that never ends. The costs quoted were measured with the debug build on the 2-core CI
// machine.

/// The most obstacles a scenario can have, `obstacles` and `random_obstacles` together. The
/// world checks every obstacle against every drone each physics step: 10 000 obstacles already
/// run 4 hunters at about real time; 150 000 would take a quarter of an hour per simulated
/// minute. The densest built-in has 24.
pub const MAX_OBSTACLES: usize = 10_000;
/// The longest `duration_s` (s): one simulated day. Hunts end in tens of seconds; a day is far
/// beyond any soak test, and a day of `scenario1` in process still ends in about 6 minutes.
pub const MAX_DURATION_S: f64 = 86_400.0;
/// The most physics steps a run can have (`duration_s / physics_dt_s`): a simulated day at the
/// default 2 ms step is 43.2 million. A step of 4 hunters costs about 1 µs.
pub const MAX_PHYSICS_STEPS: f64 = 100_000_000.0;
/// The most `planner.particles × planner.iterations × planner.segments`: every hunter evaluates
/// that many segments per plan, each plan about 0.1 µs per unit on this machine against a
/// cluttered sky, and plans every control period. 1 000 000 (about 0.1 s a plan, 70 × the
/// default 24 × 25 × 24) still fits a 0.1 s control period; the former limits, 1000 of each,
/// made a single plan take minutes.
pub const MAX_PLAN_COST: usize = 1_000_000;
/// The longest delay of `sensing.delay_s`, `links.state_delay_s` and `links.assign_delay_s` (s):
/// a hunter keeps what it receives that long. Real links and sensors are late by milliseconds to
/// a few tenths of a second.
pub const MAX_DELAY_S: f64 = 5.0;
/// The longest look-ahead of `planner.obstacle_horizon_s` and `avoidance.dodge_horizon_s` (s): the
/// dodge samples its horizon every 0.1 s for every candidate velocity, each control period.
pub const MAX_HORIZON_S: f64 = 60.0;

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
    /// Settings laid over the defaults (`profile.rs`): `"paper"` for the paper's literal
    /// choices. Keys the file sets itself win over it.
    #[serde(default, skip_serializing_if = "Profile::is_default")]
    pub profile: Profile,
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
    /// The §7 baseline's gains, used with `planner.kind = "leader_follower"`.
    #[serde(default, skip_serializing_if = "LeaderFollowerCfg::is_default")]
    pub leader_follower: LeaderFollowerCfg,
    #[serde(default)]
    pub avoidance: AvoidanceCfg,
    #[serde(default)]
    pub control: ControlCfg,
    #[serde(default)]
    pub downwash: DownwashCfg,
    #[serde(default)]
    pub sensing: SensingCfg,
    #[serde(default, skip_serializing_if = "LinksCfg::is_default")]
    pub links: LinksCfg,
    #[serde(default, skip_serializing_if = "WindCfg::is_default")]
    pub wind: WindCfg,
    #[serde(default)]
    pub vehicle: VehicleCfg,
    #[serde(default)]
    pub failsafe: FailsafeCfg,
    #[serde(default)]
    pub faults: Vec<FaultSpec>,
    /// Processes of the user's own, in any language, that run in an agent's slot:
    /// `"hunter-1" = "python3 my_hunter.py"`. The launcher starts the command (split as a
    /// shell would, run without one) in place of its own agent; `--agent` adds to it.
    #[serde(default, skip_serializing_if = "std::collections::BTreeMap::is_empty")]
    pub agents: std::collections::BTreeMap<crate::AgentId, String>,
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
    /// For tests and demos of the latency figures: woken by a tick, the hunter's process waits
    /// this long before it reads its inputs (ms). It moves the age of what it reads, not their
    /// delivery; it changes no result, only timing.
    #[serde(default, skip_serializing_if = "defaults::is_zero")]
    pub input_delay_ms: f64,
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

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct FaultSpec {
    /// `hunter-<i>`, `coordinator` or `world`: kept as written, so validation can say which
    /// agents the scenario has; it is checked (and read) as an [`crate::AgentId`].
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
