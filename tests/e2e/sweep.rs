//! `--set` and `swarmhunt sweep` end to end: an override reaches the resolved scenario.toml and a
//! batch's key, a bad one is one line and exit 2; a sweep writes one sweep.csv row per value and
//! the plot, and run again resumes without redoing a run.

use std::collections::BTreeMap;
use std::path::Path;
use std::time::Duration;

use crate::batch::{json, path};
use crate::support::{TempDir, run_ok, run_swarmhunt};

/// Far above what these short in-process runs need: the limit only turns a hang into a failure.
const LIMIT: Duration = Duration::from_secs(240);

/// Long enough for scenario2 to capture on most seeds (about 11 s), short enough to take seconds.
const DURATION: &str = "14";

/// `swarmhunt ARGS`, expected to exit 2 with one line on stderr naming `want`; returns the line.
fn refused(args: &[&str], want: &str) -> String {
    let out = run_swarmhunt(args, LIMIT);
    let err = String::from_utf8_lossy(&out.stderr).to_string();
    assert_eq!(
        out.status.code(),
        Some(2),
        "swarmhunt {}: {err}",
        args.join(" ")
    );
    assert_eq!(err.trim_end().lines().count(), 1, "not one line: {err}");
    assert!(err.contains(want), "swarmhunt {}: {err}", args.join(" "));
    assert!(!err.contains("panicked"), "{err}");
    err
}

/// The seeds a batch folder recorded, each with its progress.jsonl line: a run done again would
/// have another line (its wall time), or a second one.
fn records(dir: &Path) -> BTreeMap<u64, String> {
    let text = std::fs::read_to_string(dir.join("progress.jsonl")).expect("progress.jsonl");
    let mut by_seed = BTreeMap::new();
    for line in text.lines() {
        let v: serde_json::Value = serde_json::from_str(line).expect("a record per line");
        let seed = v["seed"].as_u64().expect("seed");
        assert!(
            by_seed.insert(seed, line.to_string()).is_none(),
            "seed {seed} recorded twice in {}",
            dir.display()
        );
    }
    by_seed
}

/// sweep.csv as (header, rows of fields); a field in quotes may hold commas.
fn csv(dir: &Path) -> (String, Vec<Vec<String>>) {
    let text = std::fs::read_to_string(dir.join("sweep.csv")).expect("sweep.csv");
    let mut lines = text.lines();
    let header = lines.next().expect("header").to_string();
    let rows = lines
        .map(|l| {
            let (mut fields, mut field, mut quoted) = (Vec::new(), String::new(), false);
            for c in l.chars() {
                match c {
                    '"' => quoted = !quoted,
                    ',' if !quoted => fields.push(std::mem::take(&mut field)),
                    c => field.push(c),
                }
            }
            fields.push(field);
            fields
        })
        .collect();
    (header, rows)
}

/// `dir/report/<stem>.png` decodes and is not one colour; the SVG parses. Returns the SVG.
fn picture(dir: &Path, stem: &str) -> String {
    let png = dir.join("report").join(format!("{stem}.png"));
    let file = std::fs::File::open(&png).unwrap_or_else(|e| panic!("{}: {e}", png.display()));
    let mut decoder = png::Decoder::new(std::io::BufReader::new(file));
    decoder.set_transformations(png::Transformations::EXPAND);
    let mut reader = decoder.read_info().expect("a PNG header");
    let mut buf = vec![0; reader.output_buffer_size()];
    let info = reader.next_frame(&mut buf).expect("a PNG frame");
    let px = info.color_type.samples();
    let pixels = &buf[..info.buffer_size()];
    let differ = pixels.chunks(px).filter(|p| *p != &pixels[..px]).count();
    assert!(
        differ > (info.width * info.height) as usize / 200,
        "{stem}.png is (nearly) one colour"
    );
    let svg = dir.join("report").join(format!("{stem}.svg"));
    let text = std::fs::read_to_string(&svg).unwrap_or_else(|e| panic!("{}: {e}", svg.display()));
    roxmltree::Document::parse(&text)
        .unwrap_or_else(|e| panic!("{} does not parse: {e}", svg.display()));
    text
}

#[test]
fn a_sweep_writes_a_row_per_value_and_the_plot_and_resumes_without_redoing_a_run() {
    let tmp = TempDir::new("sweep");
    let dir = tmp.join("noise");
    let args = [
        "sweep",
        "scenario2",
        "--param",
        "sensing.noise_m=0,0.1,0.3",
        "--seeds",
        "4",
        "--duration",
        DURATION,
        "--jobs",
        "2",
        "--out",
        path(&dir),
    ];
    let mut first = args.to_vec();
    first.push("--json");
    let out = run_ok(&first, LIMIT);
    let doc = json(&String::from_utf8_lossy(&out.stdout));
    assert_eq!(
        doc,
        json(&std::fs::read_to_string(dir.join("sweep.json")).expect("sweep.json"))
    );
    assert_eq!(doc["param"], "sensing.noise_m");
    assert_eq!(doc["complete"], true);
    assert_eq!(doc["values"], serde_json::json!(["0", "0.1", "0.3"]));

    let (header, rows) = csv(&dir);
    let columns: Vec<&str> = header.split(',').collect();
    assert_eq!(
        columns,
        [
            "value",
            "runs",
            "successes",
            "success_rate",
            "wilson_95_lo",
            "wilson_95_hi",
            "collisions_hunter",
            "capture_time_p50_s",
            "capture_time_p90_s",
            "exposure_s_max",
            "errors",
            "batch_dir"
        ]
    );
    assert_eq!(rows.len(), 3, "{rows:?}");
    let col = |name: &str| columns.iter().position(|c| *c == name).expect(name);
    let mut captured = 0;
    for (row, value) in rows.iter().zip(["0", "0.1", "0.3"]) {
        assert_eq!(row.len(), columns.len(), "{row:?}");
        assert_eq!(row[col("value")], value);
        assert_eq!(row[col("runs")], "4");
        let num = |name: &str| row[col(name)].parse::<f64>().expect(name);
        let (rate, lo, hi) = (
            num("success_rate"),
            num("wilson_95_lo"),
            num("wilson_95_hi"),
        );
        assert!(
            0.0 <= lo && lo <= rate && rate <= hi && hi <= 1.0,
            "{row:?}"
        );
        assert_eq!(rate, num("successes") / 4.0, "{row:?}");
        assert_eq!(row[col("errors")], "0");
        if !row[col("capture_time_p50_s")].is_empty() {
            captured += 1;
            assert!(
                num("capture_time_p50_s") <= num("capture_time_p90_s"),
                "{row:?}"
            );
        }
        // Each value is a batch of its own, with the value recorded in its key.
        let batch = dir.join(&row[col("batch_dir")]);
        let bj = json(&std::fs::read_to_string(batch.join("batch.json")).expect("batch.json"));
        assert_eq!(
            bj["args"]["set"],
            serde_json::json!([format!("sensing.noise_m={value}")])
        );
        assert_eq!(records(&batch).len(), 4);
    }
    assert!(captured > 0, "no value captured in {DURATION} s: {rows:?}");
    let svg = picture(&dir, "success_rate");
    assert!(svg.contains("sensing.noise_m"), "the axis is not named");
    let md = std::fs::read_to_string(dir.join("report.md")).expect("report.md");
    assert!(md.contains("](report/success_rate.png)"), "{md}");

    // The same command again: every run is there, none is done again.
    let batches: Vec<_> = rows
        .iter()
        .map(|r| dir.join(&r[col("batch_dir")]))
        .collect();
    let before: Vec<_> = batches.iter().map(|b| records(b)).collect();
    let out = run_ok(&args, LIMIT);
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains("12 of 12 runs already done"), "{err}");
    let after: Vec<_> = batches.iter().map(|b| records(b)).collect();
    assert_eq!(before, after, "a finished run was done again");

    // As if it had been stopped in its last value: two of its runs lost, sweep.csv gone.
    let kept: Vec<String> = before[2].values().take(2).cloned().collect();
    std::fs::write(
        batches[2].join("progress.jsonl"),
        format!("{}\n", kept.join("\n")),
    )
    .expect("cut progress.jsonl");
    std::fs::remove_file(dir.join("sweep.csv")).expect("rm sweep.csv");
    let out = run_ok(&args, LIMIT);
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains("10 of 12 runs already done"), "{err}");
    let resumed: Vec<_> = batches.iter().map(|b| records(b)).collect();
    assert_eq!(resumed[..2], before[..2], "a finished value was run again");
    assert_eq!(resumed[2].len(), 4);
    for (seed, line) in before[2].iter().take(2) {
        assert_eq!(&resumed[2][seed], line, "seed {seed} was run again");
    }
    let (_, rows) = csv(&dir);
    assert_eq!(rows.len(), 3);
    assert!(rows.iter().all(|r| r[col("runs")] == "4"), "{rows:?}");

    // Other arguments are another sweep: refused, not mixed in.
    let mut other = args.to_vec();
    other.extend(["--set", "formation.radius_m=3"]);
    refused(&other, "not a sweep of these arguments");
}

#[test]
fn a_sweep_of_kinds_names_them_on_its_axis_and_report_redraws_it() {
    let tmp = TempDir::new("sweep-kinds");
    let dir = tmp.join("planners");
    run_ok(
        &[
            "sweep",
            "scenario2",
            "--param",
            "planner.kind=pso_star,pso",
            "--seeds",
            "2",
            "--duration",
            DURATION,
            "--set",
            "sensing.noise_m=0.05",
            "--quiet",
            "--out",
            path(&dir),
        ],
        LIMIT,
    );
    // The axis is one slot per kind, each named (the SVG writes a text on its own line).
    let svg = picture(&dir, "success_rate");
    for kind in ["pso_star", "pso"] {
        assert!(
            svg.lines().any(|l| l.trim() == kind),
            "{kind} is not on the axis"
        );
    }
    let (_, rows) = csv(&dir);
    let values: Vec<&str> = rows.iter().map(|r| r[0].as_str()).collect();
    assert_eq!(values, ["pso_star", "pso"]);
    // Every run of every value flew the --set too.
    let doc = json(&std::fs::read_to_string(dir.join("sweep.json")).expect("sweep.json"));
    assert_eq!(
        doc["args"]["set"],
        serde_json::json!(["sensing.noise_m=0.05"])
    );
    std::fs::remove_dir_all(dir.join("report")).expect("rm report/");
    std::fs::remove_file(dir.join("sweep.csv")).expect("rm sweep.csv");
    let out = run_ok(&["report", path(&dir)], LIMIT);
    assert!(String::from_utf8_lossy(&out.stdout).contains("report.md"));
    picture(&dir, "success_rate");
    assert_eq!(csv(&dir).1.len(), 2, "report did not write sweep.csv again");
}

#[test]
fn a_bad_sweep_is_one_line_and_exit_2_before_anything_runs() {
    let tmp = TempDir::new("sweep-bad");
    let dir = tmp.join("never");
    for (param, want) in [
        (
            "sensing.nois_m=0,0.1",
            "--param: sensing.nois_m: value 0: unknown field `nois_m`",
        ),
        (
            "formation.radius_m=2,-1",
            "--param: formation.radius_m: value -1: ",
        ),
        (
            "formation.radius_m=2,wide",
            "--param: formation.radius_m: value wide: invalid type",
        ),
        ("sensing.noise_m=", "--param: sensing.noise_m: no values"),
        (
            "sensing.noise_m=0,,0.1",
            "--param: sensing.noise_m: value 2: no value",
        ),
        ("sensing.noise_m=0.1,0.1", "given twice"),
        (
            "sensing.noise_m",
            "--param: sensing.noise_m: expected KEY=V1,V2",
        ),
        ("seed=1,2", "--param: seed: a sweep sets each run's seed"),
    ] {
        refused(
            &[
                "sweep",
                "scenario2",
                "--param",
                param,
                "--seeds",
                "2",
                "--out",
                path(&dir),
            ],
            want,
        );
        assert!(!dir.exists(), "{param}: the sweep folder was made");
    }
    refused(
        &[
            "sweep",
            "scenario2",
            "--param",
            "sensing.noise_m=0,0.1",
            "--seeds",
            "2",
            "--set",
            "planner.kindd=pso",
            "--out",
            path(&dir),
        ],
        "--set: planner.kindd: unknown field",
    );
    assert!(!dir.exists());
}

#[test]
fn set_on_run_is_in_the_resolved_scenario() {
    let tmp = TempDir::new("set-run");
    let dir = tmp.join("r");
    run_ok(
        &[
            "run",
            "scenario2",
            "--transport",
            "inproc",
            "--duration",
            "2",
            "--set",
            "sensing.noise_m=0.07",
            "--set",
            "formation.radius_m=3",
            "--set",
            "planner.kind=pso",
            "--set",
            "target.behaviour.speed_mps=0.4",
            "--quiet",
            "--no-report",
            "--out",
            path(&dir),
        ],
        LIMIT,
    );
    let text = std::fs::read_to_string(dir.join("scenario.toml")).expect("scenario.toml");
    let s: toml::Table = text.parse().expect("scenario.toml is TOML");
    assert_eq!(s["sensing"]["noise_m"].as_float(), Some(0.07), "{text}");
    assert_eq!(s["formation"]["radius_m"].as_float(), Some(3.0), "{text}");
    assert_eq!(s["planner"]["kind"].as_str(), Some("pso"), "{text}");
    assert_eq!(
        s["target"]["behaviour"]["speed_mps"].as_float(),
        Some(0.4),
        "{text}"
    );
    assert_eq!(s["duration_s"].as_float(), Some(2.0), "{text}");
}

#[test]
fn set_with_an_unknown_key_or_a_bad_value_exits_2_naming_it() {
    let tmp = TempDir::new("set-bad");
    let dir = tmp.join("never");
    for (set, want) in [
        (
            "sensing.nois_m=0.1",
            "--set: sensing.nois_m: unknown field `nois_m`",
        ),
        (
            "nosuchsection.key=1",
            "--set: nosuchsection: unknown field `nosuchsection`",
        ),
        ("sensing.noise_m=-0.1", "--set: sensing.noise_m: must be"),
        (
            "formation.radius_m=wide",
            "--set: formation.radius_m: invalid type: string",
        ),
        (
            "planner.kind=bogus",
            "--set: planner.kind: unknown variant `bogus`",
        ),
        (
            "hunters[7].start=[0,0,1]",
            "--set: hunters[7].start: hunters has 4 element(s)",
        ),
        ("bounds.max=[1, 2", "--set: bounds.max: not a TOML value"),
        (
            "sensing.noise_m",
            "--set: sensing.noise_m: expected KEY=VALUE",
        ),
    ] {
        for command in ["run", "batch"] {
            let mut args = vec![command, "scenario2", "--set", set, "--out", path(&dir)];
            if command == "batch" {
                args.extend(["--seeds", "2"]);
            } else {
                args.extend(["--transport", "inproc"]);
            }
            refused(&args, want);
            assert!(!dir.exists(), "{command} --set {set}: a folder was made");
        }
    }
    refused(
        &[
            "run",
            "scenario2",
            "--seed",
            "3",
            "--set",
            "seed=4",
            "--out",
            path(&dir),
        ],
        "--set: seed: also given as --seed",
    );
    refused(
        &[
            "batch",
            "scenario2",
            "--seeds",
            "2",
            "--set",
            "seed=4",
            "--out",
            path(&dir),
        ],
        "--set: seed: a batch sets each run's seed",
    );
}

#[test]
fn a_batch_keeps_its_set_in_its_key_and_refuses_other_values_on_resume() {
    let tmp = TempDir::new("set-batch");
    let dir = tmp.join("b");
    let base = [
        "batch",
        "scenario2",
        "--seeds",
        "2",
        "--duration",
        "2",
        "--quiet",
        "--out",
        path(&dir),
    ];
    let with = |value: &'static str| {
        let mut a = base.to_vec();
        a.extend(["--set", value]);
        a
    };
    run_ok(&with("sensing.noise_m=0.1"), LIMIT);
    let doc = json(&std::fs::read_to_string(dir.join("batch.json")).expect("batch.json"));
    assert_eq!(
        doc["args"]["set"],
        serde_json::json!(["sensing.noise_m=0.1"])
    );
    // Two seconds capture nothing: both seeds fail, and their replay flies the same value.
    let failures = doc["failures"].as_array().expect("failures");
    assert_eq!(failures.len(), 2, "{doc}");
    for f in failures {
        let replay = f["replay"].as_str().expect("replay");
        assert!(replay.ends_with("--set sensing.noise_m=0.1"), "{replay}");
        let run = dir.join(f["run_dir"].as_str().expect("run_dir"));
        let s: toml::Table = std::fs::read_to_string(run.join("scenario.toml"))
            .expect("the failing seed's scenario.toml")
            .parse()
            .expect("TOML");
        assert_eq!(s["sensing"]["noise_m"].as_float(), Some(0.1));
    }
    let before = records(&dir);
    refused(
        &with("sensing.noise_m=0.2"),
        "not a batch of these arguments",
    );
    refused(&base, "not a batch of these arguments");
    run_ok(&with("sensing.noise_m=0.1"), LIMIT);
    assert_eq!(records(&dir), before, "a resumed batch ran a seed again");
}
