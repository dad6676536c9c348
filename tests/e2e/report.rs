//! `swarmhunt report`: the pictures of real runs decode at their stated size and are not blank,
//! the SVGs parse, faults and a cut-off trajectory are drawn, bad input is one line and exit 2,
//! and a batch folder gets its own report.

use std::path::Path;
use std::time::Duration;

use crate::support::{RunGuard, TempDir, assert_nothing_left, run_ok, run_swarmhunt};

const LIMIT: Duration = Duration::from_secs(300);

/// The pictures of a run report, by file stem.
const RUN_PICTURES: [&str; 6] = [
    "view3d",
    "top",
    "side",
    "vertex_distance",
    "downwash",
    "latency",
];

fn path(p: &Path) -> &str {
    p.to_str().expect("utf-8 path")
}

/// Checks that `dir/report/<stem>.png` decodes, is of a plausible size and not one colour, and
/// that `<stem>.svg` parses as XML with the same size.
fn check_picture(dir: &Path, stem: &str) {
    let png = dir.join("report").join(format!("{stem}.png"));
    let file = std::fs::File::open(&png).unwrap_or_else(|e| panic!("{}: {e}", png.display()));
    let mut decoder = png::Decoder::new(std::io::BufReader::new(file));
    decoder.set_transformations(png::Transformations::EXPAND);
    let mut reader = decoder.read_info().expect("a PNG header");
    let mut buf = vec![0; reader.output_buffer_size()];
    let info = reader.next_frame(&mut buf).expect("a PNG frame");
    let (w, h) = (info.width, info.height);
    assert!(
        (400..=2000).contains(&w) && (300..=2000).contains(&h),
        "{stem}: {w}×{h}"
    );
    let px = info.color_type.samples();
    let pixels = &buf[..info.buffer_size()];
    let first = &pixels[..px];
    let differ = pixels.chunks(px).filter(|p| *p != first).count();
    assert!(
        differ > (w * h) as usize / 200,
        "{stem}.png is (nearly) one colour: {differ} pixels differ"
    );
    let svg = dir.join("report").join(format!("{stem}.svg"));
    let text = std::fs::read_to_string(&svg).unwrap_or_else(|e| panic!("{}: {e}", svg.display()));
    let doc = roxmltree::Document::parse(&text)
        .unwrap_or_else(|e| panic!("{} does not parse: {e}", svg.display()));
    let root = doc.root_element();
    assert_eq!(root.tag_name().name(), "svg");
    assert_eq!(
        root.attribute("width"),
        Some(w.to_string().as_str()),
        "{stem}"
    );
    assert_eq!(
        root.attribute("height"),
        Some(h.to_string().as_str()),
        "{stem}"
    );
    assert!(
        root.descendants().count() > 20,
        "{stem}.svg is nearly empty"
    );
}

/// report.md shows every picture and the summary table.
fn check_page(dir: &Path, stems: &[&str]) {
    let md = std::fs::read_to_string(dir.join("report.md")).expect("report.md");
    for stem in stems {
        assert!(
            md.contains(&format!("](report/{stem}.png)")),
            "report.md does not show {stem}.png"
        );
    }
}

#[test]
fn a_run_ends_with_its_report() {
    let tmp = TempDir::new("report-run");
    let dir = tmp.join("run");
    let _guard = RunGuard::new(&dir);
    run_ok(
        &[
            "run",
            "scenario2",
            "--duration",
            "8",
            "-q",
            "--out",
            path(&dir),
        ],
        LIMIT,
    );
    for stem in RUN_PICTURES {
        check_picture(&dir, stem);
    }
    check_page(&dir, &RUN_PICTURES);
    let md = std::fs::read_to_string(dir.join("report.md")).expect("report.md");
    assert!(md.contains("| captured |"), "no summary table:\n{md}");
    assert!(dir.join("obstacles.csv").is_file());
    assert!(dir.join("vertices.csv").is_file());
    // The distance plot measures what the capture check judged, under its tolerance line.
    let svg = std::fs::read_to_string(dir.join("report/vertex_distance.svg")).expect("svg");
    assert!(
        svg.contains("the capture check judges"),
        "not the judged vertex"
    );
    assert!(svg.contains("capture tolerance"), "no tolerance line");
    // The report comes with the run's replay, linked from the page.
    let replay = std::fs::read_to_string(dir.join("replay.html")).expect("replay.html");
    assert!(replay.contains("three"), "not the replay page");
    assert!(md.contains("(replay.html)"), "{md}");
    assert_nothing_left(&dir);
}

#[test]
fn no_report_leaves_no_pictures_and_report_redraws_them() {
    let tmp = TempDir::new("report-again");
    let dir = tmp.join("run");
    run_ok(
        &[
            "run",
            "fig21",
            "--transport",
            "inproc",
            "--no-report",
            "-q",
            "--out",
            path(&dir),
        ],
        LIMIT,
    );
    assert!(!dir.join("report.md").exists());
    assert!(!dir.join("report").exists());
    let out = run_swarmhunt(&["report", path(&dir)], LIMIT);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    for stem in RUN_PICTURES {
        check_picture(&dir, stem);
    }
    // The capture of fig21 puts the formation in the 3D view's legend.
    let svg = std::fs::read_to_string(dir.join("report/view3d.svg")).expect("svg");
    assert!(
        svg.contains("formation (tetrahedron)"),
        "no formation drawn"
    );
}

#[test]
fn a_run_with_a_killed_hunter_and_a_cut_off_trajectory_report_fine() {
    let tmp = TempDir::new("report-fault");
    let dir = tmp.join("run");
    let _guard = RunGuard::new(&dir);
    run_ok(
        &[
            "run",
            "scenario2",
            "--duration",
            "6",
            "--kill",
            "hunter-1@2",
            "-q",
            "--out",
            path(&dir),
        ],
        LIMIT,
    );
    for stem in RUN_PICTURES {
        check_picture(&dir, stem);
    }
    let svg = std::fs::read_to_string(dir.join("report/vertex_distance.svg")).expect("svg");
    assert!(svg.contains("kill"), "the kill is not marked");
    assert_nothing_left(&dir);

    // A copy as a killed world leaves it: the last line of each CSV cut mid-way, no summary.
    let cut = tmp.join("cut");
    std::fs::create_dir_all(&cut).expect("mkdir");
    for f in [
        "scenario.toml",
        "events.jsonl",
        "trajectory.csv",
        "obstacles.csv",
        "vertices.csv",
    ] {
        std::fs::copy(dir.join(f), cut.join(f)).expect("copy");
    }
    for f in ["trajectory.csv", "obstacles.csv", "vertices.csv"] {
        let text = std::fs::read(cut.join(f)).expect("read");
        std::fs::write(cut.join(f), &text[..text.len() - 9]).expect("cut");
    }
    let out = run_swarmhunt(&["report", path(&cut)], LIMIT);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    for stem in ["view3d", "top", "side", "vertex_distance", "downwash"] {
        check_picture(&cut, stem);
    }
    assert!(!cut.join("report/latency.png").exists());
    let md = std::fs::read_to_string(cut.join("report.md")).expect("report.md");
    assert!(
        md.contains("cut off"),
        "the cut line is not mentioned:\n{md}"
    );

    // An older run folder, without vertices.csv: the plot says it measures the raw vertex.
    std::fs::remove_file(cut.join("vertices.csv")).expect("rm");
    let out = run_swarmhunt(&["report", path(&cut)], LIMIT);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    check_picture(&cut, "vertex_distance");
    let svg = std::fs::read_to_string(cut.join("report/vertex_distance.svg")).expect("svg");
    assert!(svg.contains("raw vertex"), "the fallback is not named");
    let md = std::fs::read_to_string(cut.join("report.md")).expect("report.md");
    assert!(md.contains("no vertices.csv"), "{md}");
}

#[test]
fn bad_input_is_one_line_and_exit_2() {
    let tmp = TempDir::new("report-bad");
    let empty = tmp.join("empty");
    std::fs::create_dir_all(&empty).expect("mkdir");
    let junk = tmp.join("junk");
    std::fs::create_dir_all(&junk).expect("mkdir");
    std::fs::write(junk.join("trajectory.csv"), "not,a,trajectory\n1,2,3\n").expect("write");
    let missing = tmp.join("missing");
    for (dir, want) in [
        (&empty, "trajectory.csv"),
        (&junk, "trajectory.csv"),
        (&missing, "missing"),
    ] {
        let out = run_swarmhunt(&["report", path(dir)], LIMIT);
        let err = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(2), "{}: {err}", dir.display());
        assert_eq!(err.trim_end().lines().count(), 1, "not one line: {err}");
        assert!(err.contains(want), "{err}");
        assert!(!err.contains("panicked"), "{err}");
    }
}

/// An empty trajectory.csv and one of random bytes: `report` and `replay` refuse each with the
/// same one line (they share one reader), naming the file and why, exit 2.
#[test]
fn report_and_replay_refuse_an_empty_or_random_trajectory_in_the_same_words() {
    let tmp = TempDir::new("report-same-words");
    let scenario = swarmhunt_shared::scenario::load("scenario1")
        .expect("scenario1")
        .to_toml();
    let junk: Vec<u8> = (0..4096u32)
        .map(|i| (i * 7919 % 251) as u8 | 0x80)
        .collect();
    for (tag, bytes, want) in [
        ("empty", Vec::new(), "trajectory.csv: empty (no header)"),
        ("junk", junk, "trajectory.csv: not a trajectory.csv"),
    ] {
        let dir = tmp.join(tag);
        std::fs::create_dir_all(&dir).expect("mkdir");
        std::fs::write(dir.join("scenario.toml"), &scenario).expect("write");
        std::fs::write(dir.join("trajectory.csv"), &bytes).expect("write");
        let mut lines = Vec::new();
        for command in ["report", "replay"] {
            let out = run_swarmhunt(&[command, path(&dir)], LIMIT);
            let err = String::from_utf8_lossy(&out.stderr).into_owned();
            assert_eq!(out.status.code(), Some(2), "{command} {tag}: {err}");
            assert_eq!(err.trim_end().lines().count(), 1, "not one line: {err}");
            assert!(err.contains(want), "{command} {tag}: {err}");
            lines.push(err);
        }
        assert_eq!(lines[0], lines[1], "report and replay differ on {tag}");
        assert!(!dir.join("replay.html").exists());
    }
}

/// One malformed row in the middle of trajectory.csv: left out by the pictures and the replay
/// alike, said in one warning line, and `report` writes report.md and the replay.html it links.
#[test]
fn a_malformed_middle_row_is_left_out_and_the_report_still_writes_its_replay() {
    let tmp = TempDir::new("report-malformed");
    let dir = tmp.join("run");
    let _guard = RunGuard::new(&dir);
    run_ok(
        &[
            "run",
            "scenario2",
            "--transport",
            "inproc",
            "--duration",
            "5",
            "--no-report",
            "-q",
            "--out",
            path(&dir),
        ],
        LIMIT,
    );
    let trajectory = dir.join("trajectory.csv");
    let text = std::fs::read_to_string(&trajectory).expect("trajectory.csv");
    let mut lines: Vec<&str> = text.lines().collect();
    assert!(lines.len() > 100, "a short run: {} lines", lines.len());
    lines[49] = "garbage,not,a,row";
    std::fs::write(&trajectory, lines.join("\n") + "\n").expect("write");

    let out = run_swarmhunt(&["report", path(&dir)], LIMIT);
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(0), "{err}");
    let warnings: Vec<&str> = err.lines().filter(|l| l.starts_with("warning:")).collect();
    assert_eq!(warnings.len(), 1, "one warning line: {err}");
    assert!(
        warnings[0].contains("trajectory.csv") && warnings[0].contains("line 50"),
        "{err}"
    );
    let md = std::fs::read_to_string(dir.join("report.md")).expect("report.md");
    assert!(md.contains("](replay.html)"), "{md}");
    assert!(
        dir.join("replay.html").is_file(),
        "report.md links a replay it did not write"
    );

    std::fs::remove_file(dir.join("replay.html")).expect("rm");
    let out = run_swarmhunt(&["replay", path(&dir)], LIMIT);
    let replay_err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(0), "{replay_err}");
    assert_eq!(replay_err.lines().next(), Some(warnings[0]), "{replay_err}");
    assert!(dir.join("replay.html").is_file());
}

#[test]
fn a_batch_folder_gets_a_batch_report() {
    let tmp = TempDir::new("report-batch");
    let dir = tmp.join("b");
    run_ok(
        &[
            "batch",
            "scenario1",
            "--seeds",
            "4",
            "--duration",
            "20",
            "--quiet",
            "--out",
            path(&dir),
        ],
        LIMIT,
    );
    // No seed's run folder was drawn by the batch itself.
    for entry in std::fs::read_dir(dir.join("runs"))
        .expect("runs/")
        .flatten()
    {
        assert!(!entry.path().join("report.md").exists());
    }
    let out = run_swarmhunt(&["report", path(&dir)], LIMIT);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    for stem in ["capture_times", "failures"] {
        check_picture(&dir, stem);
    }
    let md = std::fs::read_to_string(dir.join("report.md")).expect("report.md");
    assert!(md.contains("success rate"), "{md}");
    assert!(md.contains("## Failing seeds"), "{md}");
}
