//! Scenario files: schema, loading with one-line errors, validation, built-ins, resolution.

mod agents;
mod builtin;
mod faults;
mod overrides;
mod placement;
mod profile;
mod randomise;
mod schema;
mod validate;

pub use agents::command_words;
pub use builtin::{BUILTIN, builtin};
use faults::round_faults;
pub use faults::{FaultPlan, PlannedKill, default_respawns, round_fault, to_ticks};
pub use overrides::{Override, SET_SOURCE, check_set};
pub use schema::*;
pub use validate::validate;

use std::path::Path;

use crate::seeding;

/// A bad scenario: which file, which key, why. Displayed as one line.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("{file}: {key}: {reason}")]
pub struct ScenarioError {
    pub file: String,
    pub key: String,
    pub reason: String,
}

impl ScenarioError {
    pub fn new(file: &str, key: impl Into<String>, reason: impl Into<String>) -> Self {
        Self {
            file: file.to_string(),
            key: key.into(),
            reason: reason.into(),
        }
    }
}

/// Loads a built-in name (`scenario1`, ...) or a path to a TOML file, validated and resolved.
pub fn load(name_or_path: &str) -> Result<Scenario, ScenarioError> {
    if let Some(text) = builtin(name_or_path) {
        return parse(text, &format!("<builtin {name_or_path}>"));
    }
    parse(&read_file(name_or_path)?, name_or_path)
}

/// The text of the scenario file at `path`; a missing one is named with the built-ins there are.
fn read_file(path: &str) -> Result<String, ScenarioError> {
    if !Path::new(path).exists() {
        let names: Vec<&str> = BUILTIN.iter().map(|(n, _)| *n).collect();
        return Err(ScenarioError::new(
            path,
            "scenario",
            format!(
                "no such file and not a built-in scenario ({})",
                names.join(", ")
            ),
        ));
    }
    std::fs::read_to_string(path)
        .map_err(|e| ScenarioError::new(path, "file", format!("cannot read: {e}")))
}

/// [`load`] with the seed replaced: everything seeded (random obstacles, `[randomise]`) is drawn
/// from the new seed, exactly as if the file had said `seed = S`.
pub fn load_seeded(name_or_path: &str, seed: Option<u64>) -> Result<Scenario, ScenarioError> {
    load_with(name_or_path, seed, None)
}

/// [`load`] with the seed and the profile replaced, exactly as if the file had said `seed = S`
/// and `profile = "P"` (so a key the file sets still wins over the profile, see `profile.rs`).
pub fn load_with(
    name_or_path: &str,
    seed: Option<u64>,
    profile: Option<Profile>,
) -> Result<Scenario, ScenarioError> {
    load_set(name_or_path, seed, profile, &[])
}

/// [`load_with`], and `set` laid over the file's keys in order, as if the file said them
/// (`overrides.rs`): they win over the seed and the profile given here and over the file, and an
/// error at a key of `set` names `--set` as its source.
pub fn load_set(
    name_or_path: &str,
    seed: Option<u64>,
    profile: Option<Profile>,
    set: &[Override],
) -> Result<Scenario, ScenarioError> {
    if seed.is_none() && profile.is_none() && set.is_empty() {
        return load(name_or_path);
    }
    if set.is_empty() {
        // Load once first: a missing file or a bad key is reported as `load` reports it.
        load(name_or_path)?;
    }
    let text = match builtin(name_or_path) {
        Some(t) => t.to_string(),
        None => read_file(name_or_path)?,
    };
    let mut raw = table_of(&text, name_or_path)?;
    if let Some(seed) = seed {
        let seed = i64::try_from(seed)
            .map_err(|_| ScenarioError::new(name_or_path, "seed", "must be at most 2^63 - 1"))?;
        raw.insert("seed".into(), toml::Value::Integer(seed));
    }
    if let Some(profile) = profile {
        raw.insert("profile".into(), toml::Value::String(profile.name().into()));
    }
    overrides::apply_all(&mut raw, set)?;
    parse_table(raw, name_or_path).map_err(|e| overrides::blame(e, set))
}

/// Parses, validates and resolves scenario text; `file` only names the source in errors.
pub fn parse(text: &str, file: &str) -> Result<Scenario, ScenarioError> {
    parse_table(table_of(text, file)?, file)
}

/// The TOML table of scenario text; a syntax error names its line.
fn table_of(text: &str, file: &str) -> Result<toml::Table, ScenarioError> {
    text.parse().map_err(|e: toml::de::Error| {
        let line = e
            .span()
            .map(|s| {
                // Count newlines before the span: `lines()` would miss a span at a line's start.
                let before = &text.as_bytes()[..s.start.min(text.len())];
                format!(
                    "line {}",
                    before.iter().filter(|&&b| b == b'\n').count() + 1
                )
            })
            .unwrap_or_else(|| "syntax".to_string());
        ScenarioError::new(file, line, e.message().replace('\n', " "))
    })
}

/// [`parse`] of a table already read.
fn parse_table(table: toml::Table, file: &str) -> Result<Scenario, ScenarioError> {
    if let Some(key) = first_non_finite(&toml::Value::Table(table.clone()), String::new()) {
        return Err(ScenarioError::new(file, key, "must be a finite number"));
    }
    let given = table.clone();
    let mut scenario: Scenario = serde_path_to_error::deserialize(toml::Value::Table(table))
        .map_err(|e| {
            // `message()`, not `to_string()`: the latter appends "in `key`" without indices.
            let reason = e.inner().message().replace('\n', " ");
            // For a missing key (and an unknown one inside a `kind` table) the path names the
            // table: name the key itself.
            let field = ["missing field `", "unknown field `"]
                .iter()
                .find_map(|p| reason.strip_prefix(p))
                .and_then(|r| r.split('`').next());
            // A `kind` table reports its inner path as "at `<path>`: " (see schema::tagged).
            let (reason, inner) = match reason
                .strip_prefix("at `")
                .and_then(|r| r.split_once("`: "))
            {
                Some((inner, rest)) => (rest.to_string(), Some(inner.to_string())),
                None => (reason.clone(), None),
            };
            let field = inner.or(field.map(str::to_string));
            let field = field.as_deref();
            let key = match (e.path().to_string().as_str(), field) {
                (".", Some(field)) => field.to_string(),
                (".", None) => "(top level)".to_string(),
                (path, Some(field)) if !path.ends_with(&format!(".{field}")) && path != field => {
                    format!("{path}.{field}")
                }
                (path, _) => path.to_string(),
            };
            ScenarioError::new(file, key, reason)
        })?;
    let profile = scenario.profile;
    profile.apply(&mut scenario, &given);
    let (randomise, seed) = (scenario.randomise.clone(), scenario.seed);
    let scenario = resolve(scenario, file)?;
    validate(&scenario, file).map_err(|e| match &randomise {
        Some(r) => r.blame(e, seed),
        None => e,
    })?;
    Ok(scenario)
}

/// Finds the dotted key of the first NaN or infinity in a TOML tree.
fn first_non_finite(value: &toml::Value, path: String) -> Option<String> {
    match value {
        toml::Value::Float(f) if !f.is_finite() => Some(path),
        toml::Value::Table(t) => t.iter().find_map(|(k, v)| {
            let p = if path.is_empty() {
                k.clone()
            } else {
                format!("{path}.{k}")
            };
            first_non_finite(v, p)
        }),
        toml::Value::Array(a) => a
            .iter()
            .enumerate()
            .find_map(|(i, v)| first_non_finite(v, format!("{path}[{i}]"))),
        _ => None,
    }
}

/// Applies `[randomise]` and turns `random_obstacles` into concrete `obstacles`, so the resolved
/// file replays exactly. Both draw from their own seeded streams, in a fixed order.
fn resolve(mut s: Scenario, file: &str) -> Result<Scenario, ScenarioError> {
    round_faults(&mut s);
    if let Some(r) = s.randomise.take() {
        let mut rng = seeding::stream(s.seed, seeding::Stream::Randomise);
        r.apply(&mut s, &mut rng, file)?;
    }
    let Some(spec) = s.random_obstacles.take() else {
        return Ok(s);
    };
    placement::place_random_obstacles(&mut s, &spec, file)?;
    Ok(s)
}

impl Scenario {
    /// The resolved scenario as TOML: all defaults filled in, random obstacles made concrete.
    pub fn to_toml(&self) -> String {
        toml::to_string(self).unwrap_or_else(|e| format!("# cannot serialise scenario: {e}\n"))
    }

    pub fn ticks(&self) -> u64 {
        (self.duration_s / self.control_dt_s).round() as u64
    }

    pub fn physics_substeps(&self) -> u32 {
        (self.control_dt_s / self.physics_dt_s).round() as u32
    }
}
