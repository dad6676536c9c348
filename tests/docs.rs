//! The documentation against the code: README.md and every page under docs/.
//!
//! - every relative link resolves to a file, and a `#anchor` to a heading of it (GitHub's slugs);
//! - README.md stays a front page (at most 250 lines) and keeps its two commands;
//! - docs/reference/scenario-keys.md lists exactly the keys of the scenario schema;
//! - chapter 11's wire contract is what `swarmhunt wire` prints from the structs;
//! - every command's `--help` ends with examples, every example parses, and
//!   docs/reference/cli.md has a section per command naming each of its flags.
//!
//! Nothing here starts a binary: the command line is read through `Cli::command()`.

use std::collections::{BTreeMap, BTreeSet};
use std::path::{Path, PathBuf};

use clap::{CommandFactory, Parser};
use serde::de::DeserializeOwned;
use swarmhunt_launch::cli::Cli;
use swarmhunt_shared::scenario::{
    AvoidanceCfg, BUILTIN, Bounds, CircleSpec, ControlCfg, CylinderSpec, DownwashCfg, EvadeSpec,
    FailsafeCfg, FaultSpec, FormationCfg, HunterSpec, LeaderFollowerCfg, LinksCfg, PlannerCfg,
    RandomObstacles, Randomise, Scenario, SensingCfg, SphereSpec, TargetSpec, VehicleCfg,
    WaypointsSpec, WindCfg,
};

fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

fn read(path: &Path) -> String {
    std::fs::read_to_string(path).unwrap_or_else(|e| panic!("{}: {e}", path.display()))
}

/// README.md and every .md under docs/, in a fixed order.
fn pages() -> Vec<PathBuf> {
    fn walk(dir: &Path, out: &mut Vec<PathBuf>) {
        let mut entries: Vec<PathBuf> = std::fs::read_dir(dir)
            .unwrap_or_else(|e| panic!("{}: {e}", dir.display()))
            .flatten()
            .map(|e| e.path())
            .collect();
        entries.sort();
        for p in entries {
            if p.is_dir() {
                walk(&p, out);
            } else if p.extension().is_some_and(|x| x == "md") {
                out.push(p);
            }
        }
    }
    let mut pages = vec![root().join("README.md")];
    walk(&root().join("docs"), &mut pages);
    pages
}

// ---------------------------------------------------------------------------------------------
// Markdown, as far as these checks need it.

/// The lines of `text` outside fenced code blocks, with inline code spans blanked out, each with
/// its 1-based line number.
fn prose_lines(text: &str) -> Vec<(usize, String)> {
    let mut out = Vec::new();
    let mut fence: Option<&str> = None;
    for (i, line) in text.lines().enumerate() {
        let trimmed = line.trim_start();
        if let Some(f) = fence {
            if trimmed.starts_with(f) {
                fence = None;
            }
            continue;
        }
        if trimmed.starts_with("```") {
            fence = Some("```");
            continue;
        }
        if trimmed.starts_with("~~~") {
            fence = Some("~~~");
            continue;
        }
        out.push((i + 1, without_code_spans(line)));
    }
    out
}

/// `line` with every `code span` replaced by spaces (so links inside code are not links).
fn without_code_spans(line: &str) -> String {
    let mut out = String::with_capacity(line.len());
    let mut in_code = false;
    for c in line.chars() {
        if c == '`' {
            in_code = !in_code;
            out.push(' ');
        } else if in_code {
            out.push(' ');
        } else {
            out.push(c);
        }
    }
    out
}

/// The targets of the inline links and images of one line: `[text](target)`.
fn link_targets(line: &str) -> Vec<String> {
    let mut targets = Vec::new();
    let mut rest = line;
    while let Some(at) = rest.find("](") {
        let after = &rest[at + 2..];
        let Some(end) = after.find(')') else { break };
        let inside = after[..end].trim();
        // `[text](target "title")`: the target is the first word.
        if let Some(target) = inside.split_whitespace().next() {
            targets.push(target.trim_matches(|c| c == '<' || c == '>').to_string());
        }
        rest = &after[end..];
    }
    targets
}

/// A heading's anchor as GitHub makes it: the rendered text lower-cased, spaces to `-`, every
/// character that is not a letter, a digit, `-` or `_` dropped.
fn slug(heading: &str) -> String {
    // Rendered text: links become their text, code spans their content, emphasis goes.
    let mut text = String::new();
    let mut rest = heading;
    while let Some(open) = rest.find('[') {
        text.push_str(&rest[..open]);
        let after = &rest[open + 1..];
        match after.find("](").zip(after.find(')')) {
            Some((mid, close)) if mid < close => {
                text.push_str(&after[..mid]);
                rest = &after[close + 1..];
            }
            _ => {
                text.push('[');
                rest = after;
            }
        }
    }
    text.push_str(rest);
    text.trim()
        .to_lowercase()
        .chars()
        .filter_map(|c| match c {
            ' ' => Some('-'),
            '-' | '_' => Some(c),
            c if c.is_alphanumeric() => Some(c),
            _ => None,
        })
        .collect()
}

/// The headings of a page: (level, text), outside code blocks.
fn headings(text: &str) -> Vec<(usize, String)> {
    let mut out = Vec::new();
    let mut in_fence = false;
    for line in text.lines() {
        let t = line.trim_start();
        if t.starts_with("```") || t.starts_with("~~~") {
            in_fence = !in_fence;
            continue;
        }
        if in_fence || !line.starts_with('#') {
            continue;
        }
        let level = line.chars().take_while(|c| *c == '#').count();
        if let Some(text) = line[level..].strip_prefix(' ') {
            out.push((level, text.trim().trim_end_matches('#').trim().to_string()));
        }
    }
    out
}

/// Every anchor of a page, with GitHub's `-1`, `-2` … for repeated headings.
fn anchors(text: &str) -> BTreeSet<String> {
    let mut seen: BTreeMap<String, usize> = BTreeMap::new();
    let mut out = BTreeSet::new();
    for (_, h) in headings(text) {
        let base = slug(&h);
        let n = seen.entry(base.clone()).or_insert(0);
        out.insert(if *n == 0 {
            base.clone()
        } else {
            format!("{base}-{n}")
        });
        *n += 1;
    }
    out
}

#[test]
fn slugs_follow_githubs_rules() {
    assert_eq!(slug("Set up"), "set-up");
    assert_eq!(
        slug("The leader–follower baseline and `swarmhunt compare`"),
        "the-leaderfollower-baseline-and-swarmhunt-compare"
    );
    assert_eq!(
        slug("Table 1 and Fig. 9: PSO\\* against the standard PSO"),
        "table-1-and-fig-9-pso-against-the-standard-pso"
    );
    assert_eq!(slug("`[leader_follower]`"), "leader_follower");
    assert_eq!(slug("`[[hunters]]`"), "hunters");
    assert_eq!(
        slug("See [the guide](guide/x.md) here"),
        "see-the-guide-here"
    );
    let page = "# A\n## B\n```\n## not a heading\n```\n## B\n";
    assert_eq!(
        anchors(page),
        ["a", "b", "b-1"].map(String::from).into_iter().collect()
    );
    assert_eq!(
        link_targets("see [a](x.md#y) and ![b](p.png \"t\") but not `[c](z.md)`"),
        ["x.md#y", "p.png", "z.md"]
    );
    assert_eq!(
        link_targets(&without_code_spans("not `[c](z.md)`, [d](w.md)")),
        ["w.md"]
    );
}

// ---------------------------------------------------------------------------------------------
// Links, and the front page.

#[test]
fn every_relative_link_resolves_to_a_file_and_a_heading() {
    let pages = pages();
    assert!(pages.len() > 10, "docs/ has too few pages: {pages:?}");
    let mut broken = Vec::new();
    let mut checked = 0;
    for page in &pages {
        let text = read(page);
        let dir = page.parent().expect("a page is in a folder");
        for (line, prose) in prose_lines(&text) {
            for target in link_targets(&prose) {
                if ["http://", "https://", "mailto:"]
                    .iter()
                    .any(|s| target.starts_with(s))
                {
                    continue;
                }
                checked += 1;
                let (path, anchor) = match target.split_once('#') {
                    Some((p, a)) => (p, Some(a)),
                    None => (target.as_str(), None),
                };
                let file = if path.is_empty() {
                    page.clone()
                } else {
                    dir.join(path)
                };
                let at = format!(
                    "{}:{line}: ({target})",
                    page.strip_prefix(root()).unwrap_or(page).display()
                );
                if !file.exists() {
                    broken.push(format!("{at}: no such file {}", file.display()));
                    continue;
                }
                if let Some(anchor) = anchor {
                    if file.extension().is_none_or(|x| x != "md") {
                        broken.push(format!("{at}: an anchor into a file that is not Markdown"));
                    } else if !anchors(&read(&file)).contains(anchor) {
                        broken.push(format!("{at}: no heading #{anchor} in {}", file.display()));
                    }
                }
            }
        }
    }
    assert!(
        checked > 50,
        "only {checked} links found: is the parser broken?"
    );
    assert!(broken.is_empty(), "broken links:\n{}", broken.join("\n"));
}

#[test]
fn the_readme_is_a_front_page_with_the_two_commands() {
    let readme = read(&root().join("README.md"));
    let lines = readme.lines().count();
    assert!(
        lines <= 250,
        "README.md has {lines} lines; at most 250: move the detail into docs/"
    );
    for command in [
        "cargo run --release",
        "cargo build --workspace --all-targets && cargo test --workspace",
    ] {
        assert!(readme.contains(command), "README.md lost `{command}`");
    }
}

// ---------------------------------------------------------------------------------------------
// The scenario-key reference against the schema.

/// Why a probe stopped: the field names a derived struct asked for, or that it was not one.
#[derive(Debug)]
enum Probe {
    Fields(&'static [&'static str]),
    NotAStruct(String),
}

impl std::fmt::Display for Probe {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Probe::Fields(fields) => write!(f, "a struct of {fields:?}"),
            Probe::NotAStruct(what) => f.write_str(what),
        }
    }
}

impl std::error::Error for Probe {}

impl serde::de::Error for Probe {
    fn custom<T: std::fmt::Display>(msg: T) -> Self {
        Probe::NotAStruct(msg.to_string())
    }
}

/// A deserializer that only answers one question: serde's derive of a struct hands
/// `deserialize_struct` the names of all its fields (renames applied), which is the list of
/// keys a scenario table of that type accepts.
struct FieldNames;

impl<'de> serde::Deserializer<'de> for FieldNames {
    type Error = Probe;

    fn deserialize_any<V: serde::de::Visitor<'de>>(self, _: V) -> Result<V::Value, Probe> {
        Err(Probe::NotAStruct("asked for something else".into()))
    }

    fn deserialize_struct<V: serde::de::Visitor<'de>>(
        self,
        _name: &'static str,
        fields: &'static [&'static str],
        _: V,
    ) -> Result<V::Value, Probe> {
        Err(Probe::Fields(fields))
    }

    serde::forward_to_deserialize_any! {
        bool i8 i16 i32 i64 i128 u8 u16 u32 u64 u128 f32 f64 char str string bytes byte_buf
        option unit unit_struct newtype_struct seq tuple tuple_struct map enum identifier
        ignored_any
    }
}

/// The keys of a table of type `T`.
fn fields_of<T: DeserializeOwned>() -> &'static [&'static str] {
    match T::deserialize(FieldNames) {
        Err(Probe::Fields(f)) => f,
        Err(other) => panic!(
            "{} is not a plain derived struct ({other}): teach tests/docs.rs its keys",
            std::any::type_name::<T>()
        ),
        Ok(_) => unreachable!("the probe never gives a value"),
    }
}

/// Where each table type of the schema sits in a scenario file. `a[]` is each table of the
/// array `a`. A kind-tagged table (`target.behaviour`, `obstacles[]`) takes the keys of each of
/// its kinds, and `kind`.
fn schema_tables() -> Vec<(&'static str, &'static [&'static str])> {
    vec![
        ("", fields_of::<Scenario>()),
        ("bounds", fields_of::<Bounds>()),
        ("hunters[]", fields_of::<HunterSpec>()),
        ("target", fields_of::<TargetSpec>()),
        ("target.behaviour", &["kind"]),
        ("target.behaviour", fields_of::<CircleSpec>()),
        ("target.behaviour", fields_of::<WaypointsSpec>()),
        ("target.behaviour", fields_of::<EvadeSpec>()),
        ("obstacles[]", &["kind"]),
        ("obstacles[]", fields_of::<CylinderSpec>()),
        ("obstacles[]", fields_of::<SphereSpec>()),
        ("random_obstacles", fields_of::<RandomObstacles>()),
        ("randomise", fields_of::<Randomise>()),
        ("randomise.hunter_region", fields_of::<Bounds>()),
        ("formation", fields_of::<FormationCfg>()),
        ("planner", fields_of::<PlannerCfg>()),
        ("leader_follower", fields_of::<LeaderFollowerCfg>()),
        ("avoidance", fields_of::<AvoidanceCfg>()),
        ("control", fields_of::<ControlCfg>()),
        ("downwash", fields_of::<DownwashCfg>()),
        ("sensing", fields_of::<SensingCfg>()),
        ("links", fields_of::<LinksCfg>()),
        ("wind", fields_of::<WindCfg>()),
        ("vehicle", fields_of::<VehicleCfg>()),
        ("failsafe", fields_of::<FailsafeCfg>()),
        ("faults[]", fields_of::<FaultSpec>()),
    ]
}

/// Arrays of tables that are values, not tables of the schema: their entries are documented
/// with the key (`randomise.target_behaviours` holds `target.behaviour` tables).
const VALUE_ARRAYS: &[&str] = &["randomise.target_behaviours"];

/// Every dotted key path in a TOML value: tables recurse, arrays of tables as `a[]`.
fn key_paths(value: &toml::Value, prefix: &str, out: &mut BTreeSet<String>) {
    let join = |k: &str| {
        if prefix.is_empty() {
            k.to_string()
        } else {
            format!("{prefix}.{k}")
        }
    };
    if let toml::Value::Table(t) = value {
        for (k, v) in t {
            let path = join(k);
            out.insert(path.clone());
            if VALUE_ARRAYS.contains(&path.as_str()) {
                continue;
            }
            match v {
                toml::Value::Table(_) => key_paths(v, &path, out),
                toml::Value::Array(items) => {
                    for item in items.iter().filter(|i| i.is_table()) {
                        key_paths(item, &format!("{path}[]"), out);
                    }
                }
                _ => {}
            }
        }
    }
}

/// The keys scenarios actually use: every built-in and stress family as written (so the
/// `[randomise]` and `[random_obstacles]` they hold count) and as resolved and serialised
/// through the schema's own types (so every default shows).
fn keys_in_scenarios() -> BTreeSet<String> {
    let mut texts: Vec<(String, String)> = BUILTIN
        .iter()
        .map(|(n, t)| (n.to_string(), t.to_string()))
        .collect();
    let stress = root().join("launch/scenarios/stress");
    let mut files: Vec<PathBuf> = std::fs::read_dir(&stress)
        .expect("launch/scenarios/stress")
        .flatten()
        .map(|e| e.path())
        .filter(|p| p.extension().is_some_and(|x| x == "toml"))
        .collect();
    files.sort();
    for f in files {
        texts.push((f.display().to_string(), read(&f)));
    }
    let mut keys = BTreeSet::new();
    for (name, text) in texts {
        let raw: toml::Table = text.parse().unwrap_or_else(|e| panic!("{name}: {e}"));
        key_paths(&toml::Value::Table(raw), "", &mut keys);
        let resolved = swarmhunt_shared::scenario::parse(&text, &name)
            .unwrap_or_else(|e| panic!("{name}: {e}"));
        let value = toml::Value::try_from(&resolved).unwrap_or_else(|e| panic!("{name}: {e}"));
        key_paths(&value, "", &mut keys);
    }
    keys
}

/// The keys docs/reference/scenario-keys.md documents: the first cell of a table row when it
/// is one code span, and the tables its headings name (`## [formation]`).
fn documented_keys(page: &str) -> BTreeMap<String, usize> {
    let mut keys = BTreeMap::new();
    for (i, line) in page.lines().enumerate() {
        let cell = if let Some(row) = line.strip_prefix("| `") {
            row.split_once("` |").map(|(k, _)| k)
        } else if let Some(h) = line.strip_prefix("## `[") {
            h.trim_start_matches('[')
                .split_once(']')
                .map(|(k, _)| k.trim_end_matches(']'))
        } else {
            None
        };
        if let Some(key) = cell.filter(|k| !k.is_empty() && !k.contains(' ')) {
            keys.entry(key.to_string()).or_insert(i + 1);
        }
    }
    keys
}

/// The keys of the schema, from its types; fails if a scenario holds a key no type explains.
fn schema_keys() -> BTreeSet<String> {
    let mut keys = BTreeSet::new();
    for (table, fields) in schema_tables() {
        for f in fields {
            keys.insert(if table.is_empty() {
                f.to_string()
            } else {
                format!("{table}.{f}")
            });
        }
    }
    let unexplained: Vec<String> = keys_in_scenarios().difference(&keys).cloned().collect();
    assert!(
        unexplained.is_empty(),
        "scenarios hold keys that no type in schema_tables() (tests/docs.rs) explains — a new \
         table? add its type there: {unexplained:?}"
    );
    keys
}

#[test]
fn the_scenario_key_reference_lists_every_key_of_the_schema_and_no_other() {
    let schema = schema_keys();
    assert!(schema.len() > 100, "too few keys: {schema:?}");
    let page_path = root().join("docs/reference/scenario-keys.md");
    let documented = documented_keys(&read(&page_path));
    let missing: Vec<&String> = schema
        .iter()
        .filter(|k| !documented.contains_key(*k))
        .collect();
    let stale: Vec<String> = documented
        .iter()
        .filter(|(k, _)| !schema.contains(*k) && !schema.contains(&format!("{k}[]")))
        .map(|(k, line)| format!("{k} (line {line})"))
        .collect();
    assert!(
        missing.is_empty() && stale.is_empty(),
        "docs/reference/scenario-keys.md does not match the schema.\n\
         Keys of the schema it does not list (add a row with type, default and bounds): \
         {missing:?}\nKeys it lists that the schema does not have: {stale:?}"
    );
}

// ---------------------------------------------------------------------------------------------
// The command line: examples in --help, and the reference.

/// Every command a user can type, as its words (`["bench", "ipc"]`), the root first.
fn commands() -> Vec<(Vec<String>, clap::Command)> {
    fn walk(path: Vec<String>, cmd: &clap::Command, out: &mut Vec<(Vec<String>, clap::Command)>) {
        out.push((path.clone(), cmd.clone()));
        for sub in cmd.get_subcommands() {
            if sub.is_hide_set() || sub.get_name() == "help" {
                continue;
            }
            let mut p = path.clone();
            p.push(sub.get_name().to_string());
            walk(p, sub, out);
        }
    }
    let mut root = Cli::command();
    root.build();
    let mut out = Vec::new();
    walk(Vec::new(), &root, &mut out);
    out
}

fn title(path: &[String]) -> String {
    std::iter::once("swarmhunt")
        .chain(path.iter().map(String::as_str))
        .collect::<Vec<_>>()
        .join(" ")
}

/// The `swarmhunt ...` lines of a block of examples, comments cut off.
fn example_lines(text: &str) -> Vec<String> {
    text.lines()
        .map(|l| l.split(" #").next().unwrap_or("").trim())
        .filter(|l| *l == "swarmhunt" || l.starts_with("swarmhunt "))
        .map(str::to_string)
        .collect()
}

/// Parses an example as the binary would; help and version requests count as parsed.
fn parses(line: &str) -> Result<(), String> {
    match Cli::try_parse_from(line.split_whitespace()) {
        Ok(_) => Ok(()),
        Err(e)
            if matches!(
                e.kind(),
                clap::error::ErrorKind::DisplayHelp | clap::error::ErrorKind::DisplayVersion
            ) =>
        {
            Ok(())
        }
        Err(e) => Err(format!("`{line}`: {e}")),
    }
}

#[test]
fn every_commands_help_ends_with_examples_that_parse() {
    let commands = commands();
    assert!(commands.len() >= 17, "{} commands", commands.len());
    let mut problems = Vec::new();
    for (path, mut cmd) in commands {
        let name = title(&path);
        let after = cmd
            .get_after_help()
            .map(|s| s.to_string())
            .unwrap_or_default();
        let examples = example_lines(&after);
        if !after.starts_with("Examples:") || examples.is_empty() {
            problems.push(format!(
                "{name}: --help does not end with an Examples block"
            ));
            continue;
        }
        let help = cmd.render_long_help().to_string();
        let last = examples.last().expect("not empty");
        if !help.trim_end().ends_with(after.trim_end()) || !help.contains(last.as_str()) {
            problems.push(format!("{name}: the examples are not at the end of --help"));
        }
        for line in examples {
            if let Err(e) = parses(&line) {
                problems.push(format!("{name}: {e}"));
            }
        }
    }
    assert!(problems.is_empty(), "{}", problems.join("\n"));
}

#[test]
fn the_cli_reference_has_every_command_and_flag_and_its_examples_parse() {
    let page = read(&root().join("docs/reference/cli.md"));
    let heads = headings(&page);
    let lines: Vec<&str> = page.lines().collect();
    let mut problems = Vec::new();
    for (path, cmd) in commands() {
        let name = title(&path);
        let Some(start) = lines.iter().position(|l| {
            l.starts_with('#') && l.trim_start_matches('#').trim().trim_matches('`') == name
        }) else {
            problems.push(format!("no heading `{name}` in docs/reference/cli.md"));
            continue;
        };
        let level = lines[start].chars().take_while(|c| *c == '#').count();
        let end = lines[start + 1..]
            .iter()
            .position(|l| {
                let n = l.chars().take_while(|c| *c == '#').count();
                n > 0 && n <= level && l.chars().nth(n) == Some(' ')
            })
            .map_or(lines.len(), |i| start + 1 + i);
        let section = lines[start..end].join("\n");
        for arg in cmd.get_arguments() {
            let Some(long) = arg.get_long() else { continue };
            if arg.is_hide_set() || long == "help" || long == "version" {
                continue;
            }
            if !section.contains(&format!("--{long}")) {
                problems.push(format!(
                    "{name}: docs/reference/cli.md does not name --{long}"
                ));
            }
        }
    }
    assert!(heads.len() > 17, "{} headings", heads.len());
    let mut in_sh = false;
    let mut examples = 0;
    for line in &lines {
        if line.starts_with("```") {
            in_sh = *line == "```sh";
            continue;
        }
        if in_sh {
            for ex in example_lines(line) {
                examples += 1;
                if let Err(e) = parses(&ex) {
                    problems.push(format!("docs/reference/cli.md: {e}"));
                }
            }
        }
    }
    assert!(
        examples > 20,
        "only {examples} examples in docs/reference/cli.md"
    );
    assert!(problems.is_empty(), "{}", problems.join("\n"));
}

// ---------------------------------------------------------------------------------------------
// The wire contract in the guide.

/// Chapter 11's wire contract is what `swarmhunt wire` prints: the services, the message
/// layouts and the numbers, from the Rust structs.
#[test]
fn the_wire_contract_in_the_guide_is_the_codes() {
    let page = read(&root().join("docs/guide/11-agents-in-any-language.md"));
    let (begin, end) = (
        "<!-- swarmhunt wire: begin -->\n",
        "\n<!-- swarmhunt wire: end -->",
    );
    let start = page.find(begin).expect("the begin marker") + begin.len();
    let stop = page[start..].find(end).expect("the end marker") + start;
    let code = swarmhunt_shared::ipc::Contract::of_this_build().markdown();
    assert!(
        page[start..stop] == *code.trim_end(),
        "docs/guide/11-agents-in-any-language.md's wire contract is not the code's: paste the \
         output of `swarmhunt wire` between its markers"
    );
}
