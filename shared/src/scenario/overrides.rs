//! `--set KEY=VALUE`: one scenario key by its dotted path, laid over the file's TOML table before
//! the table is parsed. An override is therefore checked exactly as the file's own keys are (an
//! unknown key, a wrong type, a value validation refuses), a profile does not overwrite it (it
//! counts as set by the file), and the resolved scenario.toml of a run holds it.
//!
//! Keys: `name`, `sensing.noise_m`, `target.behaviour.speed_mps`, with `[i]` for an element of an
//! array (`hunters[0].start`, `bounds.max[2]`). Values: TOML (`0.1`, `3`, `true`, `[1, 2, 3]`,
//! `"text"`, `{ kind = "hover" }`); a bare word that is not TOML is a string (`pso`).

use std::fmt;
use std::str::FromStr;

use serde::{Deserialize, Serialize};

use super::ScenarioError;

/// What errors about an override name in place of a file.
pub const SET_SOURCE: &str = "--set";

/// One part of a dotted key: a key of a table, or an index into an array.
#[derive(Debug, Clone, PartialEq, Eq)]
enum Step {
    Key(String),
    Index(usize),
}

/// One `KEY=VALUE` override of a scenario key.
#[derive(Debug, Clone, PartialEq)]
pub struct Override {
    /// The key as written back (`hunters[0].start`): the form errors name keys in.
    key: String,
    steps: Vec<Step>,
    value: toml::Value,
}

impl Override {
    /// Parses `KEY=VALUE`; a bad key or value is a [`ScenarioError`] from [`SET_SOURCE`].
    pub fn parse(text: &str) -> Result<Self, ScenarioError> {
        let (key, steps, value) = split_key(text, "expected KEY=VALUE, e.g. sensing.noise_m=0.1")?;
        let value =
            parse_value(value).map_err(|reason| ScenarioError::new(SET_SOURCE, &key, reason))?;
        Ok(Self { key, steps, value })
    }

    /// `KEY=V1,V2,...` (a sweep's `--param`): one override per value, in order. Commas inside
    /// brackets, braces or quotes belong to their value (`k=[1,2],[3,4]` is two arrays).
    pub fn parse_list(text: &str) -> Result<Vec<Self>, ScenarioError> {
        let (key, steps, values) = split_key(
            text,
            "expected KEY=V1,V2,..., e.g. sensing.noise_m=0,0.1,0.2",
        )?;
        if values.trim().is_empty() {
            return Err(ScenarioError::new(SET_SOURCE, &key, "no values after ="));
        }
        let mut out: Vec<Self> = Vec::new();
        for (i, item) in split_top_level(values).into_iter().enumerate() {
            let value = parse_value(item).map_err(|reason| {
                ScenarioError::new(SET_SOURCE, &key, format!("value {}: {reason}", i + 1))
            })?;
            let o = Self {
                key: key.clone(),
                steps: steps.clone(),
                value,
            };
            if out.iter().any(|p| p.value == o.value) {
                return Err(ScenarioError::new(
                    SET_SOURCE,
                    &key,
                    format!("the value {} is given twice", o.value_text()),
                ));
            }
            out.push(o);
        }
        Ok(out)
    }

    /// The dotted key (`target.behaviour.speed_mps`).
    pub fn key(&self) -> &str {
        &self.key
    }

    pub fn value(&self) -> &toml::Value {
        &self.value
    }

    /// The value as it is written back: a bare word where that reads back as the same string,
    /// TOML otherwise (`pso`, `0.1`, `[1, 2]`, `"true"`).
    pub fn value_text(&self) -> String {
        match &self.value {
            toml::Value::String(s) if parse_value(s).as_ref() == Ok(&self.value) => s.clone(),
            v => v.to_string(),
        }
    }

    /// Is `key` this override's key, or a key inside it, or one it is inside of (`target` and
    /// `target.behaviour.speed_mps` touch; `target.start` and `target.behaviour` do not)?
    pub fn touches(&self, key: &str) -> bool {
        let inside = |long: &str, short: &str| {
            long.strip_prefix(short)
                .is_some_and(|rest| rest.is_empty() || rest.starts_with(['.', '[']))
        };
        inside(key, &self.key) || inside(&self.key, key)
    }

    /// Sets this key in `table`, making the tables on its path where there are none.
    pub fn apply(&self, table: &mut toml::Table) -> Result<(), ScenarioError> {
        let fail = |reason: String| ScenarioError::new(SET_SOURCE, &self.key, reason);
        let mut root = toml::Value::Table(std::mem::take(table));
        let result = set_in(&mut root, "", &self.steps, self.value.clone());
        if let toml::Value::Table(t) = root {
            *table = t;
        }
        result.map_err(fail)
    }
}

impl fmt::Display for Override {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{}={}", self.key, self.value_text())
    }
}

impl FromStr for Override {
    type Err = ScenarioError;

    fn from_str(s: &str) -> Result<Self, Self::Err> {
        Self::parse(s)
    }
}

/// As its text `KEY=VALUE` (in a batch's key, batch.json and sweep.json).
impl Serialize for Override {
    fn serialize<S: serde::Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        s.collect_str(self)
    }
}

impl<'de> Deserialize<'de> for Override {
    fn deserialize<D: serde::Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        let text = String::deserialize(d)?;
        Self::parse(&text).map_err(serde::de::Error::custom)
    }
}

/// Refuses two overrides of one key, or of a key and one inside it (their order would matter),
/// and an override of a key that something else given sets too: `taken` holds each such key
/// with the reason (`("seed", "also given as --seed; say it once")`).
pub fn check_set(set: &[Override], taken: &[(&str, String)]) -> Result<(), ScenarioError> {
    for (i, o) in set.iter().enumerate() {
        if let Some(other) = set[..i].iter().find(|p| p.touches(o.key())) {
            return Err(ScenarioError::new(
                SET_SOURCE,
                o.key(),
                format!("also given as --set {other}; say each key once"),
            ));
        }
        if let Some((_, reason)) = taken.iter().find(|(k, _)| o.touches(k)) {
            return Err(ScenarioError::new(SET_SOURCE, o.key(), reason.as_str()));
        }
    }
    Ok(())
}

/// Lays `set` over `table` in order, then keeps each key the user set from being redrawn by the
/// scenario's `[randomise]` (see [`reconcile_with_family`]).
pub(super) fn apply_all(table: &mut toml::Table, set: &[Override]) -> Result<(), ScenarioError> {
    for o in set {
        o.apply(table)?;
    }
    reconcile_with_family(table, set)
}

/// A family (`[randomise]`) draws some keys per seed and would overwrite an override of them.
/// A key the user sets wins:
/// - `target.behaviour.speed_mps` where the family draws the speed or the behaviour: the speed
///   range becomes that one value (`randomise.target_speed_mps = [v, v]`), so whichever
///   behaviour is drawn flies at it;
/// - any other key of `target.behaviour` where the family draws the behaviour from a list, or a
///   hunter's `start` where it draws the starts in a region, is refused with a line saying
///   which `randomise` key to set instead: replacing the draw would change more than the key.
///
/// Jitter (`randomise.*_jitter_m`) still moves a start set here, as it moves the file's.
fn reconcile_with_family(table: &mut toml::Table, set: &[Override]) -> Result<(), ScenarioError> {
    let Some(toml::Value::Table(randomise)) = table.get_mut("randomise") else {
        return Ok(());
    };
    let user_set = |key: &str| set.iter().any(|o| o.touches(key));
    let draws_behaviour = matches!(
        randomise.get("target_behaviours"),
        Some(toml::Value::Array(a)) if !a.is_empty()
    );
    let draws_speed = randomise.contains_key("target_speed_mps");
    let draws_starts = randomise.contains_key("hunter_region");
    for o in set {
        let key = o.key();
        if key == "target.behaviour.speed_mps" && (draws_behaviour || draws_speed) {
            if !user_set("randomise.target_speed_mps") {
                let v = o.value().clone();
                randomise.insert(
                    "target_speed_mps".into(),
                    toml::Value::Array(vec![v.clone(), v]),
                );
            }
        } else if o.touches("target.behaviour")
            && draws_behaviour
            && !user_set("randomise.target_behaviours")
        {
            return Err(ScenarioError::new(
                SET_SOURCE,
                key,
                "this scenario draws the target's behaviour per seed from \
                 randomise.target_behaviours: set that list instead (or \
                 randomise.target_behaviours=[] to fly target.behaviour)",
            ));
        } else if key.starts_with("hunters")
            && (key == "hunters" || key.ends_with(".start") || key.ends_with(']'))
            && draws_starts
            && !user_set("randomise.hunter_region")
        {
            return Err(ScenarioError::new(
                SET_SOURCE,
                key,
                "this scenario draws the hunters' starts per seed in randomise.hunter_region: \
                 set that instead",
            ));
        }
    }
    Ok(())
}

/// `e`, a rejection of a scenario with `set` laid over it: an error at a key the user set is
/// blamed on `--set`; any other says which overrides it was loaded with.
pub(super) fn blame(mut e: ScenarioError, set: &[Override]) -> ScenarioError {
    if set.is_empty() {
        return e;
    }
    if set.iter().any(|o| o.touches(&e.key)) {
        e.file = SET_SOURCE.to_string();
    } else {
        let given: Vec<String> = set.iter().map(ToString::to_string).collect();
        e.reason = format!("{} (with --set {})", e.reason, given.join(" --set "));
    }
    e
}

/// `KEY=REST` cut at its first `=`: the key parsed ([`parse_key`]) and the rest; a text without
/// `=` is told `expected`.
fn split_key<'t>(
    text: &'t str,
    expected: &str,
) -> Result<(String, Vec<Step>, &'t str), ScenarioError> {
    let (key, rest) = text
        .split_once('=')
        .ok_or_else(|| ScenarioError::new(SET_SOURCE, text, expected))?;
    let (key, steps) = parse_key(key.trim())?;
    Ok((key, steps, rest))
}

/// A dotted key into its steps, and written back in the form errors use.
fn parse_key(text: &str) -> Result<(String, Vec<Step>), ScenarioError> {
    let bad = |reason: &str| ScenarioError::new(SET_SOURCE, text, reason.to_string());
    if text.is_empty() {
        return Err(bad("no key before ="));
    }
    let mut steps = Vec::new();
    for part in text.split('.') {
        let (name, mut rest) = part.split_at(part.find('[').unwrap_or(part.len()));
        if name.is_empty()
            || !name
                .chars()
                .all(|c| c.is_ascii_alphanumeric() || c == '_' || c == '-')
        {
            return Err(bad(
                "a key is names of letters, digits and _ joined by dots, with [N] for an \
                 element of an array (e.g. hunters[0].start)",
            ));
        }
        steps.push(Step::Key(name.to_string()));
        while !rest.is_empty() {
            let index = rest
                .strip_prefix('[')
                .and_then(|r| r.split_once(']'))
                .and_then(|(n, tail)| Some((n.parse::<usize>().ok()?, tail)));
            let Some((n, tail)) = index else {
                return Err(bad(
                    "an index is [N] with N a whole number, e.g. hunters[0]",
                ));
            };
            steps.push(Step::Index(n));
            rest = tail;
        }
    }
    let mut key = String::new();
    for step in &steps {
        match step {
            Step::Key(k) if key.is_empty() => key.push_str(k),
            Step::Key(k) => {
                key.push('.');
                key.push_str(k);
            }
            Step::Index(n) => key.push_str(&format!("[{n}]")),
        }
    }
    Ok((key, steps))
}

/// A value as TOML; a bare word that is not TOML is a string. Text that opens like TOML (a
/// quote, a bracket, a brace) but does not parse is refused rather than taken as a string.
fn parse_value(text: &str) -> Result<toml::Value, String> {
    let text = text.trim();
    if text.is_empty() {
        return Err("no value after =".into());
    }
    match text.parse::<toml::Value>() {
        Ok(v) => Ok(v),
        Err(_) if !text.starts_with(['"', '\'', '[', '{']) && !text.contains('\n') => {
            Ok(toml::Value::String(text.to_string()))
        }
        Err(e) => Err(format!(
            "not a TOML value ({})",
            e.message().trim().replace('\n', " ")
        )),
    }
}

/// `text` cut at the commas that are not inside brackets, braces or quotes.
fn split_top_level(text: &str) -> Vec<&str> {
    let (mut depth, mut quote, mut start) = (0i32, None::<char>, 0);
    let mut parts = Vec::new();
    for (i, c) in text.char_indices() {
        match (quote, c) {
            (Some(q), c) if c == q => quote = None,
            (Some(_), _) => {}
            (None, '"' | '\'') => quote = Some(c),
            (None, '[' | '{') => depth += 1,
            (None, ']' | '}') => depth -= 1,
            (None, ',') if depth == 0 => {
                parts.push(&text[start..i]);
                start = i + 1;
            }
            _ => {}
        }
    }
    parts.push(&text[start..]);
    parts
}

/// Sets `steps` of `here` (at `path`) to `value`; the reason when the path leads through
/// something that is not a table or an array, or past an array's end.
fn set_in(
    here: &mut toml::Value,
    path: &str,
    steps: &[Step],
    value: toml::Value,
) -> Result<(), String> {
    let Some((step, rest)) = steps.split_first() else {
        *here = value;
        return Ok(());
    };
    let what = match here.type_str() {
        t @ ("integer" | "array") => format!("an {t}"),
        t => format!("a {t}"),
    };
    match (step, here) {
        (Step::Key(k), toml::Value::Table(t)) => {
            let path = if path.is_empty() {
                k.clone()
            } else {
                format!("{path}.{k}")
            };
            if let (Some(Step::Index(n)), false) = (rest.first(), t.contains_key(k)) {
                return Err(format!("{path} is not in the scenario, so it has no [{n}]"));
            }
            let next = t
                .entry(k.clone())
                .or_insert_with(|| toml::Value::Table(toml::Table::new()));
            set_in(next, &path, rest, value)
        }
        (Step::Index(n), toml::Value::Array(a)) => {
            let len = a.len();
            let next = a
                .get_mut(*n)
                .ok_or_else(|| format!("{path} has {len} element(s), so [{n}] is past its end"))?;
            set_in(next, &format!("{path}[{n}]"), rest, value)
        }
        (Step::Key(k), _) => Err(format!("{path} is {what}, not a table with a key {k}")),
        (Step::Index(n), _) => Err(format!("{path} is {what}, not an array to take [{n}] of")),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn set(text: &str) -> Override {
        Override::parse(text).unwrap_or_else(|e| panic!("{text}: {e}"))
    }

    fn refused(text: &str) -> ScenarioError {
        Override::parse(text).expect_err(text)
    }

    #[test]
    fn values_are_toml_and_a_bare_word_is_a_string() {
        assert_eq!(set("sensing.noise_m=0.1").value(), &toml::Value::Float(0.1));
        assert_eq!(
            set("formation.radius_m=3").value(),
            &toml::Value::Integer(3)
        );
        assert_eq!(set("x=-2.5").value(), &toml::Value::Float(-2.5));
        assert_eq!(
            set("avoidance.enabled=false").value(),
            &toml::Value::Boolean(false)
        );
        assert_eq!(
            set("planner.kind=pso").value(),
            &toml::Value::String("pso".into())
        );
        assert_eq!(
            set("name=\"true\"").value(),
            &toml::Value::String("true".into())
        );
        assert_eq!(
            set("bounds.max=[10, 10, 12.5]").value(),
            &toml::Value::Array(vec![10.into(), 10.into(), 12.5.into()])
        );
        let t = set("target.behaviour={ kind = \"hover\" }");
        assert_eq!(
            t.value().get("kind").and_then(|k| k.as_str()),
            Some("hover")
        );
        // Spaces around the value do not count; `=` inside a value belongs to it.
        assert_eq!(
            set("name= a=b ").value(),
            &toml::Value::String("a=b".into())
        );
        assert!(matches!(set("x=nan").value(), toml::Value::Float(f) if f.is_nan()));
    }

    #[test]
    fn keys_are_dotted_with_indices() {
        assert_eq!(
            set("target.behaviour.speed_mps=1.2").key(),
            "target.behaviour.speed_mps"
        );
        assert_eq!(set(" hunters[0].start =[1,2,3]").key(), "hunters[0].start");
        assert_eq!(set("bounds.max[2]=12").key(), "bounds.max[2]");
        assert_eq!(set("a[1][2]=0").key(), "a[1][2]");
    }

    #[test]
    fn bad_overrides_name_the_key_and_the_reason() {
        for (text, key, reason) in [
            ("sensing.noise_m", "sensing.noise_m", "expected KEY=VALUE"),
            ("=1", "", "no key before ="),
            ("sensing.noise_m=", "sensing.noise_m", "no value after ="),
            ("sensing..noise_m=1", "sensing..noise_m", "a key is names"),
            ("hunters[x].start=1", "hunters[x].start", "an index is [N]"),
            ("hunters[0.start=1", "hunters[0.start", "an index is [N]"),
            ("bounds.max=[1, 2", "bounds.max", "not a TOML value"),
            ("name=\"open", "name", "not a TOML value"),
        ] {
            let e = refused(text);
            assert_eq!(e.file, SET_SOURCE, "{text}");
            assert_eq!(e.key, key, "{text}");
            assert!(e.reason.contains(reason), "{text}: {e}");
            assert!(!e.to_string().contains('\n'), "{text}: {e}");
        }
    }

    #[test]
    fn an_override_sets_the_key_and_makes_its_tables() {
        let mut t: toml::Table = "seed = 1\nhunters = [{ start = [0, 0, 0] }]\n[target]\nstart = [1, 1, 1]\nbehaviour = { kind = \"circle\", speed_mps = 0.1 }\nbounds = { max = [1, 2, 3] }".parse().expect("toml");
        for text in [
            "sensing.noise_m=0.1",
            "target.behaviour.speed_mps=1.2",
            "hunters[0].start=[5, 5, 5]",
            "target.bounds.max[2]=9",
            "seed=4",
        ] {
            set(text)
                .apply(&mut t)
                .unwrap_or_else(|e| panic!("{text}: {e}"));
        }
        assert_eq!(t["sensing"]["noise_m"].as_float(), Some(0.1));
        assert_eq!(t["target"]["behaviour"]["speed_mps"].as_float(), Some(1.2));
        assert_eq!(t["target"]["behaviour"]["kind"].as_str(), Some("circle"));
        assert_eq!(t["hunters"][0]["start"][0].as_integer(), Some(5));
        assert_eq!(t["target"]["bounds"]["max"][2].as_integer(), Some(9));
        assert_eq!(t["seed"].as_integer(), Some(4));
        for (text, reason) in [
            ("seed.x=1", "seed is an integer, not a table with a key x"),
            (
                "hunters[3].start=[0, 0, 0]",
                "hunters has 1 element(s), so [3] is past its end",
            ),
            (
                "target[0]=1",
                "target is a table, not an array to take [0] of",
            ),
            (
                "obstacles[0].radius_m=1",
                "obstacles is not in the scenario, so it has no [0]",
            ),
        ] {
            let e = set(text).apply(&mut t).expect_err(text);
            assert_eq!(
                (e.file.as_str(), e.reason.as_str()),
                (SET_SOURCE, reason),
                "{text}"
            );
            assert_eq!(e.key, set(text).key());
        }
    }

    #[test]
    fn the_text_reads_back_as_the_same_override() {
        for text in [
            "planner.kind=pso_star",
            "sensing.noise_m=0.1",
            "formation.radius_m=3",
            "name=\"true\"",
            "name=\"12\"",
            "name=\" padded \"",
            "bounds.max=[10, 10, 12]",
            "hunters[1].start=[1.5, 2.0, 0.0]",
            "target.behaviour={ kind = \"hover\" }",
        ] {
            let o = set(text);
            let again = set(&o.to_string());
            assert_eq!(again, o, "{text} -> {o}");
        }
        assert_eq!(set("planner.kind=pso").to_string(), "planner.kind=pso");
        assert_eq!(set("planner.kind=\"pso\"").to_string(), "planner.kind=pso");
        assert_eq!(set("name=\"true\"").to_string(), "name=\"true\"");
        let json = serde_json::to_string(&set("sensing.noise_m=0.25")).expect("json");
        assert_eq!(json, "\"sensing.noise_m=0.25\"");
        let back: Override = serde_json::from_str(&json).expect("back");
        assert_eq!(back, set("sensing.noise_m=0.25"));
    }

    #[test]
    fn touching_keys_are_the_same_key_or_one_inside_the_other() {
        let o = set("target.behaviour.speed_mps=1");
        assert!(o.touches("target.behaviour.speed_mps"));
        assert!(o.touches("target.behaviour"));
        assert!(o.touches("target"));
        assert!(!o.touches("target.start"));
        assert!(!o.touches("target.behaviour.speed"));
        assert!(set("hunters=[]").touches("hunters[0].start"));
        assert!(!set("hunter=[]").touches("hunters[0].start"));
    }

    #[test]
    fn a_list_is_cut_at_its_top_level_commas() {
        let v = Override::parse_list("sensing.noise_m=0,0.05, 0.1").expect("list");
        let values: Vec<String> = v.iter().map(Override::value_text).collect();
        assert_eq!(values, ["0", "0.05", "0.1"]);
        assert!(v.iter().all(|o| o.key() == "sensing.noise_m"));
        let v = Override::parse_list("randomise.target_speed_mps=[0.5, 0.5],[1,1]").expect("list");
        assert_eq!(v.len(), 2);
        assert_eq!(v[1].value_text(), "[1, 1]");
        let v = Override::parse_list("planner.kind=pso_star,pso").expect("list");
        assert_eq!(v[1].value(), &toml::Value::String("pso".into()));
        let v = Override::parse_list("name=\"a,b\",c").expect("list");
        assert_eq!(v[0].value_text(), "a,b");
        for (text, reason) in [
            ("sensing.noise_m=", "no values after ="),
            ("sensing.noise_m= ", "no values after ="),
            ("sensing.noise_m=0,,1", "value 2: no value after ="),
            ("sensing.noise_m=0,1,", "value 3: no value after ="),
            ("sensing.noise_m=0.1,0.1", "the value 0.1 is given twice"),
            ("sensing.noise_m", "expected KEY=V1,V2"),
        ] {
            let e = Override::parse_list(text).expect_err(text);
            assert!(e.reason.contains(reason), "{text}: {e}");
            assert_eq!(e.file, SET_SOURCE);
        }
    }

    #[test]
    fn a_family_keeps_a_speed_the_user_sets_and_refuses_what_it_would_redraw() {
        let family = "hunters = [{ start = [0, 0, 0] }]\n[target]\nbehaviour = { kind = \"circle\", speed_mps = 0.8 }\n\
                      [randomise]\ntarget_speed_mps = [0.6, 1.0]\n\
                      target_behaviours = [{ kind = \"evade\", speed_mps = 0.8 }]\n\
                      hunter_region = { min = [0, 0, 0], max = [1, 1, 1] }\n";
        let mut t: toml::Table = family.parse().expect("toml");
        apply_all(&mut t, &[set("target.behaviour.speed_mps=1.2")]).expect("speed");
        let speed = &t["randomise"]["target_speed_mps"];
        assert_eq!(speed.as_array().map(Vec::len), Some(2));
        assert_eq!(speed[0].as_float(), Some(1.2));
        assert_eq!(speed[1].as_float(), Some(1.2));
        for text in [
            "target.behaviour.radius_m=3",
            "target.behaviour={ kind = \"hover\" }",
        ] {
            let mut t: toml::Table = family.parse().expect("toml");
            let e = apply_all(&mut t, &[set(text)]).expect_err(text);
            assert!(e.reason.contains("randomise.target_behaviours"), "{e}");
            assert_eq!(e.key, set(text).key());
        }
        let mut t: toml::Table = family.parse().expect("toml");
        let e = apply_all(&mut t, &[set("hunters[0].start=[1, 1, 1]")]).expect_err("start");
        assert!(e.reason.contains("randomise.hunter_region"), "{e}");
        // Replacing the list itself is the user's choice; then the behaviour key is theirs.
        let mut t: toml::Table = family.parse().expect("toml");
        apply_all(
            &mut t,
            &[
                set("randomise.target_behaviours=[]"),
                set("target.behaviour.radius_m=3"),
            ],
        )
        .expect("own list");
    }

    #[test]
    fn an_error_at_a_key_set_is_blamed_on_set() {
        let given = [set("sensing.noise_m=-1")];
        let e = blame(
            ScenarioError::new("f.toml", "sensing.noise_m", "must be >= 0"),
            &given,
        );
        assert_eq!(e.to_string(), "--set: sensing.noise_m: must be >= 0");
        let e = blame(
            ScenarioError::new("f.toml", "hunters[0].start", "outside the bounds"),
            &given,
        );
        assert_eq!(
            e.to_string(),
            "f.toml: hunters[0].start: outside the bounds (with --set sensing.noise_m=-1)"
        );
        let e = blame(ScenarioError::new("f.toml", "k", "r"), &[]);
        assert_eq!(e.to_string(), "f.toml: k: r");
    }

    #[test]
    fn a_loaded_scenario_holds_every_key_set() {
        use crate::scenario::{PlannerKind, load_set};
        let given = [
            set("sensing.noise_m=0.1"),
            set("formation.radius_m=3"),
            set("planner.kind=pso"),
            set("target.behaviour.speed_mps=0.5"),
            set("duration_s=5"),
        ];
        let s = load_set("scenario2", Some(3), None, &given).expect("scenario2");
        assert_eq!(s.sensing.noise_m, 0.1);
        assert_eq!(s.formation.radius_m, 3.0);
        assert_eq!(s.planner.kind, PlannerKind::Pso);
        assert_eq!((s.duration_s, s.seed), (5.0, 3));
        let toml = s.to_toml();
        assert!(toml.contains("speed_mps = 0.5"), "{toml}");
        // What is set wins over a profile, as the file's own keys do.
        let s = load_set(
            "scenario2",
            None,
            Some(crate::scenario::Profile::Paper),
            &[set("planner.shortcut=true")],
        )
        .expect("paper");
        assert!(s.planner.shortcut);
        // A family's drawn speed gives way to the one set; every behaviour flies it.
        for seed in 1..6 {
            let s = load_set(
                "target-fast",
                Some(seed),
                None,
                &[set("target.behaviour.speed_mps=1.2")],
            )
            .expect("target-fast");
            let toml = s.to_toml();
            assert!(toml.contains("speed_mps = 1.2"), "seed {seed}: {toml}");
        }
    }

    #[test]
    fn a_bad_key_or_value_set_is_refused_as_in_a_file() {
        use crate::scenario::load_set;
        for (text, key, reason) in [
            (
                "sensing.nois_m=0.1",
                "sensing.nois_m",
                "unknown field `nois_m`",
            ),
            ("nosuchkey=1", "nosuchkey", "unknown field `nosuchkey`"),
            ("formation.radius_m=-1", "formation.radius_m", "must be"),
            (
                "formation.radius_m=wide",
                "formation.radius_m",
                "invalid type: string",
            ),
            (
                "sensing.noise_m=inf",
                "sensing.noise_m",
                "must be a finite number",
            ),
            (
                "planner.kind=bogus",
                "planner.kind",
                "unknown variant `bogus`",
            ),
            (
                "target.behaviour.colour=1",
                "target.behaviour.colour",
                "unknown field",
            ),
        ] {
            let e = load_set("scenario2", None, None, &[set(text)]).expect_err(text);
            assert_eq!(e.file, SET_SOURCE, "{text}: {e}");
            assert_eq!(e.key, key, "{text}: {e}");
            assert!(e.reason.contains(reason), "{text}: {e}");
        }
    }

    #[test]
    fn a_key_is_set_once() {
        let given = [set("sensing.noise_m=0.1"), set("seed=3")];
        assert!(check_set(&given, &[]).is_ok());
        let taken = [("seed", "also given as --seed; say it once".to_string())];
        let e = check_set(&given, &taken).expect_err("seed");
        assert_eq!(
            e.to_string(),
            "--set: seed: also given as --seed; say it once"
        );
        let twice = [
            set("target.behaviour.speed_mps=1"),
            set("target={ start = [0, 0, 1] }"),
        ];
        let e = check_set(&twice, &[]).expect_err("inside");
        assert_eq!(
            e.to_string(),
            "--set: target: also given as --set target.behaviour.speed_mps=1; say each key once"
        );
    }
}
