//! Profiles: a named set of settings laid over a scenario's defaults.
//!
//! The defaults depart from the paper where its literal choices fly worse or leave a hunt
//! exposed (docs/deviations.md says where and why). `profile = "paper"` (a top-level key) or
//! `--profile paper` (`swarmhunt run`, `swarmhunt batch`) puts the paper's literal choices back
//! wherever a key can switch them, so a user can fly both and see what the defaults buy.
//!
//! Precedence: a key the file sets itself wins over the profile; the profile wins over the
//! defaults. The profile is applied while the scenario is parsed, before resolution and
//! validation, so the resolved scenario.toml of a run shows every value it flew with (and
//! keeps `profile = "paper"`, which is then a no-op: every key is set in that file).

use std::fmt;
use std::str::FromStr;

use serde::{Deserialize, Serialize};

use super::{AccelLimit, Ranking, Replan, Scenario};

/// A named set of settings; `default` changes nothing.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Profile {
    #[default]
    Default,
    /// The paper's literal choices wherever a key can switch them.
    Paper,
}

/// One setting of a profile: the dotted key it sets and where in the paper it comes from.
pub struct Setting {
    pub key: &'static str,
    /// The paper's equation, section or line; or why the default is an extension.
    pub source: &'static str,
    set: fn(&mut Scenario),
}

impl fmt::Debug for Setting {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.debug_struct("Setting")
            .field("key", &self.key)
            .field("source", &self.source)
            .finish_non_exhaustive()
    }
}

/// Integral clamp that stands for "none": no hunt comes near it (an error of 10 m held for a
/// simulated day integrates to 8.6e5 m·s), and it stays a finite number a TOML file can hold.
pub const NO_INTEGRAL_LIMIT: f64 = 1.0e6;

/// The paper profile, in the order of the file's sections.
const PAPER: &[Setting] = &[
    Setting {
        key: "formation.staging",
        source: "Algorithm 1: a hunter holds wherever it crosses the gate range",
        set: |s| s.formation.staging = false,
    },
    Setting {
        key: "planner.ranking",
        source: "eq 6: pbest and gbest by J = L + β·C_vio alone",
        set: |s| s.planner.ranking = Ranking::Cost,
    },
    Setting {
        key: "planner.shortcut",
        source: "§2.1: PSO* always optimises (no straight-line shortcut)",
        set: |s| s.planner.shortcut = false,
    },
    Setting {
        key: "planner.replan",
        source: "§2.1, Fig. 13: a new plan every control period",
        set: |s| s.planner.replan = Replan::EveryTick,
    },
    Setting {
        key: "planner.obstacle_horizon_s",
        source: "§2.1: obstacles planned around where they are, not where they will be",
        set: |s| s.planner.obstacle_horizon_s = 0.0,
    },
    Setting {
        key: "planner.cruise_speed_mps",
        source: "§7.2: V_max reached (the cruise speed and the controller's speed cap are \
                 vehicle.max_speed_mps)",
        set: |s| s.planner.cruise_speed_mps = s.vehicle.max_speed_mps,
    },
    Setting {
        key: "avoidance.dodge",
        source: "§3: flocking avoidance only (the dodge of walking obstacles is an extension)",
        set: |s| s.avoidance.dodge = false,
    },
    Setting {
        key: "control.kpx",
        source: "eq 26",
        set: |s| s.control.kpx = [0.95, 0.95, 1.0],
    },
    Setting {
        key: "control.kpv",
        source: "eq 27",
        set: |s| s.control.kpv = [0.08, 0.08, 0.3],
    },
    Setting {
        key: "control.kiv",
        source: "eq 28",
        set: |s| s.control.kiv = [0.02, 0.02, 0.02],
    },
    Setting {
        key: "control.integral_limit",
        source: "eq 24: no anti-windup clamp",
        set: |s| s.control.integral_limit = NO_INTEGRAL_LIMIT,
    },
    Setting {
        key: "control.accel_limit",
        source: "§7.2: a_max = ±5 m/s² per axis",
        set: |s| s.control.accel_limit = AccelLimit::PerAxis,
    },
    Setting {
        key: "sensing.filter_gain",
        source: "§5: the controller reads the state itself (no filter)",
        set: |s| s.sensing.filter_gain = 1.0,
    },
];

impl Profile {
    pub const ALL: [Profile; 2] = [Profile::Default, Profile::Paper];

    pub fn name(self) -> &'static str {
        match self {
            Profile::Default => "default",
            Profile::Paper => "paper",
        }
    }

    pub fn is_default(&self) -> bool {
        *self == Profile::Default
    }

    /// What the profile sets.
    pub fn settings(self) -> &'static [Setting] {
        match self {
            Profile::Default => &[],
            Profile::Paper => PAPER,
        }
    }

    /// Sets each of the profile's keys in `s` that `given` (the file's own table, before
    /// defaults) does not set. Returns the keys it set. Settings derived from another key
    /// (the paper's cruise speed is the vehicle's max speed) read `s` as the file resolved it.
    pub fn apply(self, s: &mut Scenario, given: &toml::Table) -> Vec<&'static str> {
        let mut applied = Vec::new();
        for setting in self.settings() {
            if !is_set(given, setting.key) {
                (setting.set)(s);
                applied.push(setting.key);
            }
        }
        applied
    }
}

/// Does the table set the dotted `key`?
fn is_set(table: &toml::Table, key: &str) -> bool {
    let mut parts = key.split('.').peekable();
    let mut t = table;
    while let Some(part) = parts.next() {
        match (t.get(part), parts.peek()) {
            (None, _) => return false,
            (Some(_), None) => return true,
            (Some(toml::Value::Table(inner)), Some(_)) => t = inner,
            (Some(_), Some(_)) => return false,
        }
    }
    false
}

impl fmt::Display for Profile {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.name())
    }
}

/// An unknown profile name: the message lists the known ones.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error("unknown profile `{0}` (known: default, paper)")]
pub struct UnknownProfile(pub String);

impl FromStr for Profile {
    type Err = UnknownProfile;

    fn from_str(s: &str) -> Result<Self, Self::Err> {
        Profile::ALL
            .into_iter()
            .find(|p| p.name() == s)
            .ok_or_else(|| UnknownProfile(s.to_string()))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::scenario::{self, ControlCfg, PlannerCfg, SensingCfg};

    const BASE: &str = "name = \"t\"\n[[hunters]]\nstart = [3.0, 0.0, 3.0]\n\
        [target]\nstart = [0.0, 0.0, 3.0]\n";

    fn parse(extra_top: &str, sections: &str) -> Scenario {
        let text = format!("{extra_top}{BASE}{sections}");
        scenario::parse(&text, "t.toml").unwrap_or_else(|e| panic!("{e}\n{text}"))
    }

    #[test]
    fn the_papers_scenarios_under_the_paper_profile_fly_an_ideal_world() {
        for name in ["scenario1", "scenario2", "fig21"] {
            let s = scenario::load_with(name, None, Some(Profile::Paper)).expect(name);
            let sense = &s.sensing;
            assert_eq!(
                (
                    sense.noise_m,
                    sense.velocity_noise_mps,
                    sense.dropout,
                    sense.delay_s
                ),
                (0.0, 0.0, 0.0, 0.0),
                "{name}"
            );
            assert_eq!(
                (sense.own_noise_m(), sense.own_bias_m),
                (0.0, 0.0),
                "{name}"
            );
            assert!(s.links.is_default() && s.wind.is_calm(), "{name}");
        }
    }

    #[test]
    fn the_paper_profile_sets_the_papers_values() {
        let s = parse("profile = \"paper\"\n", "");
        assert_eq!(s.profile, Profile::Paper);
        assert_eq!(s.control.kpx, [0.95, 0.95, 1.0]);
        assert_eq!(s.control.kpv, [0.08, 0.08, 0.3]);
        assert_eq!(s.control.kiv, [0.02, 0.02, 0.02]);
        assert_eq!(s.control.integral_limit, NO_INTEGRAL_LIMIT);
        assert_eq!(s.control.accel_limit, AccelLimit::PerAxis);
        assert_eq!(s.planner.ranking, Ranking::Cost);
        assert!(!s.planner.shortcut);
        assert_eq!(s.planner.replan, Replan::EveryTick);
        assert_eq!(s.planner.obstacle_horizon_s, 0.0);
        assert_eq!(s.planner.cruise_speed_mps, s.vehicle.max_speed_mps);
        assert!(!s.formation.staging);
        assert!(!s.avoidance.dodge);
        assert_eq!(s.sensing.filter_gain, 1.0);
        // The paper's world is ideal: the profile turns no uncertainty on.
        let ideal = SensingCfg {
            filter_gain: 1.0,
            ..SensingCfg::default()
        };
        assert_eq!(s.sensing, ideal);
        // Nothing else moves.
        let d = parse("", "");
        let untouched = Scenario {
            profile: Profile::Paper,
            control: s.control.clone(),
            planner: s.planner.clone(),
            formation: s.formation.clone(),
            avoidance: s.avoidance.clone(),
            sensing: s.sensing.clone(),
            ..d
        };
        assert_eq!(s, untouched);
    }

    /// Every paper setting departs from the default, except Kpx (eq 26), which the default
    /// already takes from the paper: the profile pins it all the same.
    #[test]
    fn every_paper_setting_departs_from_the_default() {
        const ALREADY_THE_PAPERS: &[&str] = &["control.kpx"];
        let d = parse("", "");
        for setting in Profile::Paper.settings() {
            let mut s = d.clone();
            (setting.set)(&mut s);
            let same = ALREADY_THE_PAPERS.contains(&setting.key);
            assert_eq!(
                s == d,
                same,
                "{}: departs from the default: {}",
                setting.key,
                !same
            );
        }
    }

    #[test]
    fn the_default_profile_changes_nothing() {
        let plain = parse("", "");
        assert_eq!(plain.profile, Profile::Default);
        assert_eq!(plain.control, ControlCfg::default());
        assert_eq!(plain.planner, PlannerCfg::default());
        assert_eq!(plain.sensing, SensingCfg::default());
        let named = parse("profile = \"default\"\n", "");
        assert_eq!(named, plain);
        // And it is not written out: a default resolved file is what it was before profiles.
        assert!(!plain.to_toml().contains("profile"));
    }

    #[test]
    fn keys_the_file_sets_win_over_the_profile() {
        let s = parse(
            "profile = \"paper\"\n",
            "[control]\nkpv = [0.3, 0.3, 0.3]\n[planner]\nshortcut = true\n\
             [vehicle]\nmax_speed_mps = 3.0\n",
        );
        assert_eq!(s.control.kpv, [0.3, 0.3, 0.3], "the file's kpv");
        assert_eq!(s.control.kiv, [0.02, 0.02, 0.02], "the profile's kiv");
        assert!(s.planner.shortcut, "the file's shortcut");
        assert_eq!(s.planner.ranking, Ranking::Cost, "the profile's ranking");
        // Derived from the file's vehicle.
        assert_eq!(s.planner.cruise_speed_mps, 3.0);
        let s = parse(
            "profile = \"paper\"\n",
            "[planner]\ncruise_speed_mps = 2.0\n",
        );
        assert_eq!(s.planner.cruise_speed_mps, 2.0);
    }

    #[test]
    fn the_resolved_file_replays_the_profile_exactly() {
        let s = parse(
            "profile = \"paper\"\n",
            "[control]\nkpv = [0.3, 0.3, 0.3]\n",
        );
        let text = s.to_toml();
        assert!(text.contains("profile = \"paper\""), "{text}");
        let again = scenario::parse(&text, "resolved.toml").expect("valid");
        assert_eq!(again, s);
    }

    #[test]
    fn names_parse_and_unknown_ones_are_named() {
        for p in Profile::ALL {
            assert_eq!(p.name().parse::<Profile>(), Ok(p));
        }
        let e = "fast".parse::<Profile>().expect_err("unknown");
        assert_eq!(
            e.to_string(),
            "unknown profile `fast` (known: default, paper)"
        );
        let bad = scenario::parse(&format!("profile = \"fast\"\n{BASE}"), "t.toml")
            .expect_err("unknown profile in a file");
        assert_eq!(bad.key, "profile", "{bad}");
    }

    #[test]
    fn is_set_reads_dotted_keys() {
        let t: toml::Table = "a = 1\n[b]\nc = 2\n".parse().expect("toml");
        assert!(is_set(&t, "a"));
        assert!(is_set(&t, "b.c"));
        assert!(is_set(&t, "b"));
        assert!(!is_set(&t, "b.d"));
        assert!(!is_set(&t, "a.c"));
        assert!(!is_set(&t, "z.c"));
    }
}
