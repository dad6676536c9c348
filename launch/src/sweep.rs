//! `swarmhunt sweep`: one batch per value of one scenario key, in one folder, and the success
//! rate against the value (SPEC §12, breaking points). This module is the logic without the
//! terminal: the plans, the folder and its resume, the rows of sweep.csv and sweep.json.
//!
//! Sweep folder:
//! - `<KEY>=<VALUE>/`: the batch of one value (a batch folder, [`crate::batch`]), named after the
//!   value alone, so a value keeps its folder when others are added to the list;
//! - `sweep.csv`, `sweep.json`: one row per value, derived from the batch folders' records and
//!   rewritten after every run; `report.md` and `report/` (the plot), by [`crate::report`].
//!
//! A resume: sweep.json's `args` ([`SweepKey`]) must match, and then each value's batch folder
//! resumes as a batch does (its own key, with the value as a `--set`, and the scenario's
//! fingerprint); a value not run before starts its batch.

use std::fmt::Write as _;
use std::path::{Path, PathBuf};

use serde::{Deserialize, Serialize};
use swarmhunt_shared::scenario::{self, Override, PlannerKind, Profile, SET_SOURCE, ScenarioError};

use crate::batch::store::{is_empty_out, read_json_args, read_progress};
use crate::batch::{
    BatchError, BatchKey, Overrides, Percentiles, Plan, Report, SeedRecord, Store, by_key, fnv1a,
    taken_keys,
};

pub const JSON_FILE: &str = "sweep.json";
pub const CSV_FILE: &str = "sweep.csv";
/// What errors about the swept key name in place of a file.
pub const PARAM_SOURCE: &str = "--param";

/// `--param KEY=V1,V2,...`: one override per value ([`Override::parse_list`]), an error named as
/// the param's.
pub fn parse_param(text: &str) -> Result<Vec<Override>, BatchError> {
    Ok(Override::parse_list(text).map_err(as_param)?)
}

/// `e` named as an error of `--param`.
fn as_param(e: ScenarioError) -> ScenarioError {
    ScenarioError {
        file: PARAM_SOURCE.to_string(),
        ..e
    }
}

/// The columns of sweep.csv.
pub const CSV_HEADER: &str = "value,runs,successes,success_rate,wilson_95_lo,wilson_95_hi,\
collisions_hunter,capture_time_p50_s,capture_time_p90_s,exposure_s_max,errors,batch_dir";

/// What makes two sweeps the same sweep: everything but the values (each value's batch folder
/// checks its own batch, so values may be added or dropped between runs of a sweep).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct SweepKey {
    pub scenario: String,
    /// The swept key (`sensing.noise_m`).
    pub param: String,
    pub first_seed: u64,
    pub seeds: u64,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub duration_s: Option<f64>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub profile: Option<Profile>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub planner: Option<PlannerKind>,
    /// `--set` of every value's batch, sorted by key.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub set: Vec<Override>,
}

/// One value of the sweep and its batch.
#[derive(Debug, Clone)]
pub struct Value {
    /// The value as `--param` took it (`KEY=VALUE`).
    pub setting: Override,
    pub plan: Plan,
    /// Its batch folder, relative to the sweep folder.
    pub folder: String,
}

impl Value {
    /// The value's text (`0.1`, `pso`).
    pub fn text(&self) -> String {
        self.setting.value_text()
    }
}

/// What one sweep runs.
#[derive(Debug, Clone)]
pub struct SweepPlan {
    pub key: SweepKey,
    pub values: Vec<Value>,
    /// The scenario's own name (for the default folder and the report).
    pub name: String,
}

impl SweepPlan {
    /// Checks everything before anything runs: the values (one per `--param` value, all of one
    /// key, parsed by [`parse_param`]), the flags, and the scenario with each value (loaded once
    /// with the first seed, as a batch checks it).
    pub fn new(
        scenario: &str,
        values: Vec<Override>,
        first_seed: u64,
        seeds: u64,
        base: Overrides,
        jobs: usize,
        keep_runs: bool,
    ) -> Result<Self, BatchError> {
        let Some(first) = values.first() else {
            return Err(BatchError::Args(format!("{PARAM_SOURCE}: no values")));
        };
        let param = first.key().to_string();
        // The swept key, as a `--set` of every run, is not one the flags set.
        scenario::check_set(std::slice::from_ref(first), &taken_keys(&base, "a sweep"))
            .map_err(as_param)?;
        if let Some(o) = base.set.iter().find(|o| o.touches(&param)) {
            return Err(ScenarioError::new(
                PARAM_SOURCE,
                &param,
                format!("also given as --set {o}; a swept key takes its values from --param"),
            )
            .into());
        }
        let mut planned = Vec::with_capacity(values.len());
        for setting in values {
            let mut overrides = base.clone();
            overrides.set.push(setting.clone());
            let plan = Plan::new(scenario, first_seed, seeds, overrides, jobs, keep_runs).map_err(
                |e| match e {
                    BatchError::Scenario(e) if e.file == SET_SOURCE && setting.touches(&e.key) => {
                        BatchError::Scenario(ScenarioError {
                            reason: format!("value {}: {}", setting.value_text(), e.reason),
                            ..as_param(e)
                        })
                    }
                    other => other,
                },
            )?;
            planned.push(Value {
                folder: folder_name(&setting),
                setting,
                plan,
            });
        }
        Ok(Self {
            key: SweepKey {
                scenario: scenario.to_string(),
                param,
                first_seed,
                seeds,
                duration_s: base.duration_s,
                profile: base.profile,
                planner: base.planner,
                set: by_key(base.set),
            },
            name: planned[0].plan.name.clone(),
            values: planned,
        })
    }

    /// The plan of the sweep recorded in `dir`'s sweep.json, without loading the scenario (so a
    /// sweep folder copied from elsewhere can be reported on): its key and its values.
    pub fn recorded(dir: &Path) -> Result<Self, String> {
        let (doc, key): (_, SweepKey) = read_json_args(dir, JSON_FILE)?;
        let texts: Vec<String> = serde_json::from_value(doc["values"].clone())
            .map_err(|e| format!("{JSON_FILE}: values: {e}"))?;
        let mut values = Vec::with_capacity(texts.len());
        for t in texts {
            let setting = Override::parse(&format!("{}={t}", key.param))
                .map_err(|e| format!("{JSON_FILE}: values: {e}"))?;
            let mut set = key.set.clone();
            set.push(setting.clone());
            let batch = BatchKey {
                scenario: key.scenario.clone(),
                first_seed: key.first_seed,
                seeds: key.seeds,
                duration_s: key.duration_s,
                // Not needed to read records; a resume never uses a recorded plan.
                scenario_fingerprint: String::new(),
                profile: key.profile,
                planner: key.planner,
                shard: None,
                set: by_key(set),
            };
            values.push(Value {
                folder: folder_name(&setting),
                setting,
                plan: Plan {
                    key: batch,
                    name: key.scenario.clone(),
                    jobs: 1,
                    keep_runs: false,
                },
            });
        }
        let name = doc["scenario"]
            .as_str()
            .unwrap_or(&key.scenario)
            .to_string();
        Ok(Self { key, values, name })
    }

    /// Every value as a number, when every value is one (the plot's x axis is then numeric, else
    /// one slot per value).
    pub fn numbers(&self) -> Option<Vec<f64>> {
        self.values
            .iter()
            .map(|v| match v.setting.value() {
                toml::Value::Integer(i) => Some(*i as f64),
                toml::Value::Float(f) => Some(*f),
                _ => None,
            })
            .collect()
    }

    /// Are all values numbers ([`SweepPlan::numbers`])?
    pub fn numeric(&self) -> bool {
        self.numbers().is_some()
    }

    /// How many runs the sweep has: every seed of every value.
    pub fn runs(&self) -> u64 {
        self.values.len() as u64 * self.key.seeds
    }
}

/// A value's batch folder: `<KEY>=<VALUE>`, with anything but letters, digits, `.`, `_`, `-`
/// and `=` turned into `_` and then a hash of the value added, so two values never share one.
pub fn folder_name(setting: &Override) -> String {
    let text = setting.to_string();
    let safe: String = text
        .chars()
        .map(|c| {
            if c.is_ascii_alphanumeric() || "._-=".contains(c) {
                c
            } else {
                '_'
            }
        })
        .collect();
    if safe == text && !safe.starts_with('.') {
        safe
    } else {
        let hash = fnv1a(text.as_bytes()) as u32;
        format!("{}-{hash:08x}", safe.trim_start_matches('.'))
    }
}

/// One value's figures: a row of sweep.csv and of sweep.json's `rows`.
#[derive(Debug, Clone, Serialize)]
pub struct Row {
    pub value: String,
    /// Seeds with a result (the batch's `done`).
    pub runs: u64,
    pub successes: u64,
    /// `null` before any run.
    pub success_rate: Option<f64>,
    pub wilson_95: [f64; 2],
    pub collisions_hunter: u64,
    pub capture_time_s: Option<Percentiles>,
    pub exposure_s_max: Option<f64>,
    pub errors: u64,
    pub batch_dir: String,
}

impl Row {
    /// The row of `value` from its batch's report (the batch code's statistics).
    pub fn new(value: &Value, report: &Report) -> Self {
        Self {
            value: value.text(),
            runs: report.done,
            successes: report.successes,
            success_rate: (report.done > 0).then_some(report.success_rate),
            wilson_95: report.wilson_95,
            collisions_hunter: report.collisions.hunter,
            capture_time_s: report.capture_time_s.clone(),
            exposure_s_max: report.exposure_s_max,
            errors: report.errors,
            batch_dir: value.folder.clone(),
        }
    }

    /// The row of `value` from what its batch folder in `dir` holds (nothing: no runs).
    pub fn read(dir: &Path, value: &Value) -> Self {
        let records: std::collections::BTreeMap<u64, SeedRecord> =
            read_progress(&batch_dir(dir, value), value.plan.seed_list())
                .into_iter()
                .map(|(seed, (_, rec))| (seed, rec))
                .collect();
        Self::new(value, &Report::new(&value.plan, &records, 0.0))
    }

    fn csv(&self) -> String {
        let f =
            |v: Option<f64>, digits: usize| v.map_or(String::new(), |v| format!("{v:.digits$}"));
        let ran = self.runs > 0;
        [
            csv_field(&self.value),
            self.runs.to_string(),
            self.successes.to_string(),
            f(self.success_rate, 4),
            f(ran.then_some(self.wilson_95[0]), 4),
            f(ran.then_some(self.wilson_95[1]), 4),
            self.collisions_hunter.to_string(),
            f(self.capture_time_s.as_ref().map(|p| p.p50), 3),
            f(self.capture_time_s.as_ref().map(|p| p.p90), 3),
            f(self.exposure_s_max, 3),
            self.errors.to_string(),
            csv_field(&self.batch_dir),
        ]
        .join(",")
    }
}

/// A CSV field: quoted when it holds a comma, a quote or a line break (an array value does).
fn csv_field(text: &str) -> String {
    if text.contains([',', '"', '\n', '\r']) {
        format!("\"{}\"", text.replace('"', "\"\""))
    } else {
        text.to_string()
    }
}

/// sweep.json.
#[derive(Debug, Clone, Serialize)]
pub struct SweepReport {
    pub scenario: String,
    pub param: String,
    /// In the order given; each value's batch is in its row's `batch_dir`.
    pub values: Vec<String>,
    pub first_seed: u64,
    pub seeds: u64,
    /// Every value's batch has every seed.
    pub complete: bool,
    pub rows: Vec<Row>,
    /// What a resume checks.
    pub args: SweepKey,
}

impl SweepReport {
    pub fn new(plan: &SweepPlan, rows: Vec<Row>) -> Self {
        Self {
            scenario: plan.name.clone(),
            param: plan.key.param.clone(),
            values: plan.values.iter().map(Value::text).collect(),
            first_seed: plan.key.first_seed,
            seeds: plan.key.seeds,
            complete: rows.iter().all(|r| r.runs == plan.key.seeds),
            rows,
            args: plan.key.clone(),
        }
    }

    /// sweep.csv.
    pub fn csv(&self) -> String {
        let mut text = format!("{CSV_HEADER}\n");
        for r in &self.rows {
            let _ = writeln!(text, "{}", r.csv());
        }
        text
    }

    /// Rewrites sweep.csv and sweep.json in `dir`, each whole or not at all.
    pub fn write(&self, dir: &Path) -> anyhow::Result<()> {
        use swarmhunt_shared::runfolder::write_atomic;
        write_atomic(&dir.join(CSV_FILE), self.csv().as_bytes())?;
        let json = serde_json::to_string_pretty(self)?;
        write_atomic(&dir.join(JSON_FILE), format!("{json}\n").as_bytes())?;
        Ok(())
    }
}

/// The rows of every value from what `dir` holds.
pub fn read_rows(dir: &Path, plan: &SweepPlan) -> Vec<Row> {
    plan.values.iter().map(|v| Row::read(dir, v)).collect()
}

/// Makes `dir` the folder of `plan`'s sweep and writes sweep.json at once (from then on the
/// folder is resumable); returns whether it held this sweep already (a resume). A folder
/// holding anything else is refused, or taken with `force` (then each value's batch folder is
/// still resumed if it holds that very batch, and cleared otherwise, see [`open_batch`]).
pub fn claim(dir: &Path, plan: &SweepPlan, force: bool) -> Result<bool, BatchError> {
    let out = |reason: String| BatchError::Out {
        dir: dir.to_path_buf(),
        reason,
    };
    let empty = is_empty_out(dir)?;
    let resume = !empty && SweepPlan::recorded(dir).is_ok_and(|r| r.key == plan.key);
    if !empty && !resume && !force {
        return Err(out(
            "not empty and not a sweep of these arguments (use another folder, or --force to \
             start afresh)"
                .into(),
        ));
    }
    std::fs::create_dir_all(dir).map_err(|e| out(format!("cannot create: {e}")))?;
    SweepReport::new(plan, read_rows(dir, plan))
        .write(dir)
        .map_err(|e| out(format!("cannot write the sweep files: {e:#}")))?;
    Ok(resume)
}

/// Opens the batch folder of one value: resumed if it holds this batch, started if it is new;
/// one of another batch is refused, or cleared with `force`.
pub fn open_batch(dir: &Path, value: &Value, force: bool) -> Result<Store, BatchError> {
    Store::open(&batch_dir(dir, value), &value.plan, force)
}

/// The batch folder of `value`.
pub fn batch_dir(dir: &Path, value: &Value) -> PathBuf {
    dir.join(&value.folder)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn set(text: &str) -> Override {
        Override::parse(text).expect(text)
    }

    #[test]
    fn a_value_names_its_folder_and_no_two_share_one() {
        assert_eq!(
            folder_name(&set("sensing.noise_m=0.1")),
            "sensing.noise_m=0.1"
        );
        assert_eq!(folder_name(&set("planner.kind=pso")), "planner.kind=pso");
        let a = folder_name(&set("randomise.target_speed_mps=[1, 1]"));
        let b = folder_name(&set("randomise.target_speed_mps=[1, 2]"));
        assert!(a.starts_with("randomise.target_speed_mps=_1__1_-"), "{a}");
        assert_ne!(a, b);
        assert!(!a.contains('/') && !a.contains(' '));
        let c = folder_name(&set("name=\"a/b\""));
        assert!(!c.contains('/'), "{c}");
    }

    #[test]
    fn csv_fields_with_commas_are_quoted() {
        assert_eq!(csv_field("0.1"), "0.1");
        assert_eq!(csv_field("[1, 2]"), "\"[1, 2]\"");
        assert_eq!(csv_field("say \"hi\", then"), "\"say \"\"hi\"\", then\"");
    }

    /// Why a sweep of `param` over `base` is refused.
    fn refused(param: &str, base: Overrides) -> String {
        let values = parse_param(param).expect("list");
        SweepPlan::new("scenario2", values, 1, 2, base, 1, false)
            .expect_err(param)
            .to_string()
    }

    #[test]
    fn a_bad_value_is_named_as_the_param() {
        let e = refused("formation.radius_m=2,-1", Overrides::default());
        assert!(
            e.starts_with("--param: formation.radius_m: value -1: "),
            "{e}"
        );
        let e = refused("sensing.nois_m=0.1", Overrides::default());
        assert!(
            e.starts_with("--param: sensing.nois_m: value 0.1: unknown field"),
            "{e}"
        );
        let e = refused("seed=1,2", Overrides::default());
        assert!(
            e.starts_with("--param: seed: a sweep sets each run's seed"),
            "{e}"
        );
        let base = Overrides {
            set: vec![set("sensing={ noise_m = 0.2 }")],
            ..Overrides::default()
        };
        let e = refused("sensing.noise_m=0,0.1", base);
        assert!(e.contains("also given as --set sensing="), "{e}");
    }

    #[test]
    fn a_sweep_plans_one_batch_per_value_with_the_value_set() {
        let values = Override::parse_list("planner.kind=pso_star,pso").expect("list");
        let base = Overrides {
            duration_s: Some(5.0),
            set: vec![set("sensing.noise_m=0.05")],
            ..Overrides::default()
        };
        let plan = SweepPlan::new("scenario2", values, 3, 2, base, 1, false).expect("plan");
        assert!(!plan.numeric());
        assert_eq!(plan.key.param, "planner.kind");
        let sets: Vec<Vec<String>> = plan
            .values
            .iter()
            .map(|v| v.plan.key.set.iter().map(ToString::to_string).collect())
            .collect();
        assert_eq!(
            sets,
            [
                ["planner.kind=pso_star", "sensing.noise_m=0.05"],
                ["planner.kind=pso", "sensing.noise_m=0.05"]
            ]
        );
        assert_ne!(
            plan.values[0].plan.key.scenario_fingerprint,
            plan.values[1].plan.key.scenario_fingerprint
        );
        assert!(
            plan.values[1].plan.replay(4).ends_with(
                "--seed 4 --duration 5 --set planner.kind=pso --set sensing.noise_m=0.05"
            )
        );
    }
}
