//! Fuzzing of scenario loading (SPEC §8): the built-in scenarios, as written and as resolved
//! (every key present), are mutated one key at a time — a value replaced by one of the wrong
//! type, out of range, NaN, huge or negative; a key dropped; an unknown key added; the text cut
//! short — and loaded. Loading must never panic, and every rejection must be one line that names
//! the key that was mutated.
//!
//! `PROPTEST_CASES` sets the number of cases (default [`DEFAULT_CASES`], about two seconds in
//! a debug build). `tests/fuzz_corpus/` keeps inputs the fuzzer found interesting; a regular test
//! replays them.

use std::path::Path;
use std::sync::OnceLock;

use proptest::prelude::*;
use proptest::sample::Index;
use swarmhunt_shared::ScenarioError;
use swarmhunt_shared::scenario::{self, BUILTIN};
use toml::Value;

/// Cases per run when `PROPTEST_CASES` is not set.
const DEFAULT_CASES: u32 = 2000;

/// One step of a path into a TOML document.
#[derive(Debug, Clone, PartialEq)]
enum Step {
    Key(String),
    Index(usize),
}

/// The dotted key of a path as the errors write it: `hunters[0].start[1]`.
fn dotted(path: &[Step]) -> String {
    let mut s = String::new();
    for step in path {
        match step {
            Step::Key(k) if s.is_empty() => s.push_str(k),
            Step::Key(k) => {
                s.push('.');
                s.push_str(k);
            }
            Step::Index(i) => s.push_str(&format!("[{i}]")),
        }
    }
    s
}

/// The paths of every node below `v` (tables, arrays and values), depth first.
fn nodes(v: &Value, prefix: &mut Vec<Step>, out: &mut Vec<Vec<Step>>) {
    match v {
        Value::Table(t) => {
            for (k, child) in t {
                prefix.push(Step::Key(k.clone()));
                out.push(prefix.clone());
                nodes(child, prefix, out);
                prefix.pop();
            }
        }
        Value::Array(a) => {
            for (i, child) in a.iter().enumerate() {
                prefix.push(Step::Index(i));
                out.push(prefix.clone());
                nodes(child, prefix, out);
                prefix.pop();
            }
        }
        _ => {}
    }
}

fn node_mut<'a>(root: &'a mut Value, path: &[Step]) -> Option<&'a mut Value> {
    path.iter().try_fold(root, |v, step| match (step, v) {
        (Step::Key(k), Value::Table(t)) => t.get_mut(k),
        (Step::Index(i), Value::Array(a)) => a.get_mut(*i),
        _ => None,
    })
}

/// A document to mutate: its name, its text, its tree and the paths of its nodes.
#[derive(Debug)]
struct Base {
    name: String,
    text: String,
    tree: Value,
    nodes: Vec<Vec<Step>>,
}

/// Every built-in as written and as resolved (all defaults filled in, so every key is there).
fn bases() -> &'static [Base] {
    static BASES: OnceLock<Vec<Base>> = OnceLock::new();
    BASES.get_or_init(|| {
        let mut texts: Vec<(String, String)> = Vec::new();
        for (name, text) in BUILTIN {
            texts.push((name.to_string(), text.to_string()));
            let resolved = scenario::load(name).expect("a built-in loads");
            texts.push((format!("{name} (resolved)"), resolved.to_toml()));
        }
        texts
            .into_iter()
            .map(|(name, text)| {
                let tree = Value::Table(text.parse().expect("a built-in is TOML"));
                let mut all = Vec::new();
                nodes(&tree, &mut Vec::new(), &mut all);
                Base {
                    name,
                    text,
                    tree,
                    nodes: all,
                }
            })
            .collect()
    })
}

/// What replaces a value.
#[derive(Debug, Clone)]
enum Replacement {
    Value(Value),
    /// The original number times this (a count grows a thousandfold, a radius turns negative).
    Scale(f64),
}

#[derive(Debug, Clone)]
enum Mutation {
    Replace(Index, Replacement),
    Drop(Index),
    /// An unknown key added to a table (the document itself or one below it).
    Unknown(Index),
    /// The text cut at this fraction of its length.
    Truncate(f64),
}

fn replacement() -> impl Strategy<Value = Replacement> {
    let fixed = prop_oneof![
        Just(Value::String(String::new())),
        Just(Value::String("x".into())),
        Just(Value::Boolean(true)),
        Just(Value::Integer(-1)),
        Just(Value::Integer(0)),
        Just(Value::Integer(i64::MAX)),
        Just(Value::Integer(i64::MIN)),
        Just(Value::Float(-1.0)),
        Just(Value::Float(0.0)),
        Just(Value::Float(-0.0)),
        Just(Value::Float(1e300)),
        Just(Value::Float(-1e300)),
        Just(Value::Float(1e-300)),
        Just(Value::Float(f64::NAN)),
        Just(Value::Float(f64::INFINITY)),
        Just(Value::Float(f64::NEG_INFINITY)),
        Just(Value::Array(vec![])),
        Just(Value::Array(vec![Value::Float(1.0)])),
        Just(Value::Table(toml::Table::new())),
        any::<f64>().prop_map(Value::Float),
        any::<i64>().prop_map(Value::Integer),
    ];
    prop_oneof![
        3 => fixed.prop_map(Replacement::Value),
        1 => prop_oneof![
            Just(-1.0),
            Just(0.0),
            Just(1e-6),
            Just(1e3),
            Just(1e6),
            Just(1e12)
        ]
        .prop_map(Replacement::Scale),
    ]
}

fn mutation() -> impl Strategy<Value = (usize, Mutation)> {
    let m = prop_oneof![
        6 => (any::<Index>(), replacement()).prop_map(|(i, r)| Mutation::Replace(i, r)),
        2 => any::<Index>().prop_map(Mutation::Drop),
        1 => any::<Index>().prop_map(Mutation::Unknown),
        1 => (0.0..1.0f64).prop_map(Mutation::Truncate),
    ];
    (0..bases().len(), m)
}

const UNKNOWN_KEY: &str = "zz_fuzz";

/// A mutated document: its text, and the path of the key that was mutated (`None` for a cut).
#[derive(Debug)]
struct Mutant {
    text: String,
    key: Option<Vec<Step>>,
    /// Loading must fail (a NaN, an unknown key); otherwise it may succeed.
    must_fail: bool,
}

fn apply(base: &Base, m: &Mutation) -> Option<Mutant> {
    let mut tree = base.tree.clone();
    let (key, must_fail) = match m {
        Mutation::Truncate(f) => {
            let mut at = (base.text.len() as f64 * f) as usize;
            while !base.text.is_char_boundary(at) {
                at -= 1;
            }
            return Some(Mutant {
                text: base.text[..at].to_string(),
                key: None,
                must_fail: false,
            });
        }
        Mutation::Replace(i, r) => {
            let path = i.get(&base.nodes).clone();
            let node = node_mut(&mut tree, &path)?;
            let new = match r {
                Replacement::Value(v) => v.clone(),
                Replacement::Scale(k) => match node {
                    Value::Integer(n) => Value::Integer((*n as f64 * k) as i64),
                    Value::Float(x) => Value::Float(*x * k),
                    _ => return None,
                },
            };
            let must_fail = matches!(new, Value::Float(x) if !x.is_finite());
            *node = new;
            (path, must_fail)
        }
        Mutation::Drop(i) => {
            let path = i.get(&base.nodes).clone();
            let (last, parent) = path.split_last()?;
            let Step::Key(k) = last else {
                // Array elements are not keys; dropping one renumbers the rest.
                return None;
            };
            match node_mut(&mut tree, parent)? {
                Value::Table(t) => t.remove(k),
                _ => return None,
            };
            (path, false)
        }
        Mutation::Unknown(i) => {
            // Index 0 of the choices is the document itself.
            let mut tables: Vec<Vec<Step>> = vec![vec![]];
            tables.extend(
                base.nodes
                    .iter()
                    .filter(|p| matches!(node_mut(&mut tree.clone(), p), Some(Value::Table(_))))
                    .cloned(),
            );
            let mut path = i.get(&tables).clone();
            match node_mut(&mut tree, &path)? {
                Value::Table(t) => t.insert(UNKNOWN_KEY.into(), Value::Integer(1)),
                _ => return None,
            };
            path.push(Step::Key(UNKNOWN_KEY.into()));
            (path, true)
        }
    };
    let Value::Table(t) = tree else {
        return None;
    };
    // Some trees have no TOML text (a table where an array of tables was): nothing to load.
    let text = toml::to_string(&t).ok()?;
    Some(Mutant {
        text,
        key: Some(key),
        must_fail,
    })
}

/// The names an error may use for the key at `path`: the dotted key itself, or an enclosing
/// key below the top level (`hunters[0].start` for `hunters[0].start[1]`, `obstacles[2]` for
/// `obstacles[2].center[0]`): a start outside the bounds is the start's fault as a whole.
fn names(path: &[Step]) -> Vec<String> {
    (1..=path.len())
        .rev()
        .filter(|&k| k == path.len() || k >= 2)
        .map(|k| dotted(&path[..k]))
        .collect()
}

/// Everything wrong with how `text` loaded; `key`, if given, must be named by a rejection.
fn problems(text: &str, key: Option<&[Step]>, must_fail: bool) -> Vec<String> {
    let loaded = std::panic::catch_unwind(|| scenario::parse(text, "fuzz.toml"));
    let mut problems = Vec::new();
    let err: ScenarioError = match loaded {
        Err(_) => return vec!["loading panicked".into()],
        Ok(Ok(_)) if must_fail => return vec!["loaded, but must be rejected".into()],
        Ok(Ok(_)) => return problems,
        Ok(Err(e)) => e,
    };
    let line = err.to_string();
    if line.contains('\n') || line.contains('\r') {
        problems.push(format!("the error is not one line: {line:?}"));
    }
    if err.key.trim().is_empty() || err.reason.trim().is_empty() {
        problems.push(format!("the error has no key or no reason: {line:?}"));
    }
    if let Some(key) = key {
        let names = names(key);
        if !names.iter().any(|n| line.contains(n.as_str())) {
            problems.push(format!("the error names none of {names:?}: {line:?}"));
        }
    }
    problems
}

fn config() -> ProptestConfig {
    let mut config = ProptestConfig::default();
    if std::env::var_os("PROPTEST_CASES").is_none() {
        config.cases = DEFAULT_CASES;
    }
    config
}

proptest! {
    #![proptest_config(config())]

    #[test]
    fn a_mutated_builtin_loads_or_is_rejected_in_one_line_naming_the_key(
        (b, m) in mutation()
    ) {
        let base = &bases()[b];
        if let Some(mutant) = apply(base, &m) {
            let found = problems(&mutant.text, mutant.key.as_deref(), mutant.must_fail);
            prop_assert!(
                found.is_empty(),
                "{} mutated by {:?} (key {:?}):\n{}\n--- text ---\n{}",
                base.name,
                m,
                mutant.key.as_deref().map(dotted),
                found.join("\n"),
                mutant.text
            );
        }
    }
}

/// The first line of a corpus file says what loading it must do: `# expect: ok`, or
/// `# expect: <key>` for a rejection that names `<key>`.
#[test]
fn the_fuzz_corpus_replays() {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/fuzz_corpus");
    let mut files: Vec<_> = std::fs::read_dir(&dir)
        .unwrap_or_else(|e| panic!("{}: {e}", dir.display()))
        .map(|e| e.expect("dir entry").path())
        .filter(|p| p.extension().is_some_and(|x| x == "toml"))
        .collect();
    files.sort();
    assert!(!files.is_empty(), "no corpus in {}", dir.display());
    let mut found = Vec::new();
    for file in &files {
        let path = file.to_str().expect("UTF-8 path");
        let text = std::fs::read_to_string(file).expect("read corpus file");
        let expect = text
            .lines()
            .next()
            .and_then(|l| l.strip_prefix("# expect: "))
            .unwrap_or_else(|| panic!("{path}: the first line must be `# expect: ...`"))
            .trim();
        match (expect, scenario::load(path)) {
            ("ok", Ok(_)) => {}
            ("ok", Err(e)) => found.push(format!("{path}: must load, got {e}")),
            (_, Ok(_)) => found.push(format!("{path}: loaded, must name {expect}")),
            (key, Err(e)) => {
                let line = e.to_string();
                if line.contains('\n') || !line.starts_with(&format!("{path}: ")) {
                    found.push(format!("{path}: not one line about the file: {line:?}"));
                }
                if !line.contains(key) {
                    found.push(format!("{path}: does not name {key}: {line:?}"));
                }
            }
        }
    }
    assert!(found.is_empty(), "{}", found.join("\n"));
}
