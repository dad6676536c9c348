//! The report of a batch folder: the success rate, a histogram of capture times, the failures by
//! kind, and a table of the failing seeds with links to the run folders the batch kept (it keeps
//! a failing seed's folder, and a successful one's only with `--keep-runs`).

use std::collections::BTreeMap;
use std::fmt::Write as _;
use std::path::{Path, PathBuf};

use plotters::coord::Shift;
use plotters::prelude::*;

use super::draw::{DrawResult, Figure, OrText, SANS, count_label, count_labels, render};
use super::{REPORT_FILE, ReportError, Written, cell, pictures_dir};
use crate::batch::{JSON_FILE, PROGRESS_FILE, SeedRecord, run_dir};

/// Writes the report of the batch folder `dir`.
pub fn report(dir: &Path) -> Result<Written, ReportError> {
    let json_path = dir.join(JSON_FILE);
    let text = std::fs::read_to_string(&json_path)
        .map_err(|e| ReportError::bad(&json_path, e.to_string()))?;
    let summary: serde_json::Value = serde_json::from_str(&text)
        .map_err(|e| ReportError::bad(&json_path, format!("not JSON: {e}")))?;
    if !summary.is_object() || summary.get("success_rate").is_none() {
        return Err(ReportError::bad(
            &json_path,
            "not a batch.json (no success_rate)",
        ));
    }
    let records = read_records(dir);
    let out = pictures_dir(dir)?;
    let times: Vec<f64> = records
        .iter()
        .filter_map(|r| r.metrics.as_ref()?.capture_time_s)
        .collect();
    let kinds = failure_kinds(&records);
    let name = summary["scenario"].as_str().unwrap_or("batch").to_string();
    let mut pictures = vec![(
        "Capture times".to_string(),
        render(
            &out,
            &Histogram {
                name: &name,
                times: &times,
            },
        )?,
    )];
    pictures.push((
        "Failures by kind".to_string(),
        render(
            &out,
            &Failures {
                name: &name,
                kinds: &kinds,
            },
        )?,
    ));
    let page = dir.join(REPORT_FILE);
    std::fs::write(&page, markdown(dir, &summary, &records, &kinds, &pictures))
        .map_err(|e| ReportError::write(&page, e))?;
    Ok(Written {
        page,
        pictures: pictures.into_iter().flat_map(|(_, f)| f).collect(),
        warnings: Vec::new(),
    })
}

/// progress.jsonl's records, one per seed (the first of each), in seed order; a torn line is
/// left out.
fn read_records(dir: &Path) -> Vec<SeedRecord> {
    let text = std::fs::read_to_string(dir.join(PROGRESS_FILE)).unwrap_or_default();
    let mut by_seed: BTreeMap<u64, SeedRecord> = BTreeMap::new();
    for line in text.lines() {
        if let Ok(r) = serde_json::from_str::<SeedRecord>(line) {
            by_seed.entry(r.seed).or_insert(r);
        }
    }
    by_seed.into_values().collect()
}

/// The kind of a failure reason: the measured value of `exposure 0.73 s` and the message of
/// `error: ...` are left out so that equal kinds count together.
pub fn failure_kind(reason: &str) -> String {
    if reason.starts_with("exposure") {
        format!("downwash exposure > {} s", crate::batch::MAX_EXPOSURE_S)
    } else if reason.starts_with("error") {
        "error".into()
    } else {
        reason.to_string()
    }
}

/// How many failing seeds had each kind of reason (a seed can have several).
fn failure_kinds(records: &[SeedRecord]) -> Vec<(String, usize)> {
    let mut counts: BTreeMap<String, usize> = BTreeMap::new();
    for r in records.iter().filter(|r| !r.success) {
        let mut kinds: Vec<String> = r.reasons.iter().map(|s| failure_kind(s)).collect();
        kinds.dedup();
        for k in kinds {
            *counts.entry(k).or_default() += 1;
        }
    }
    counts.into_iter().collect()
}

/// Histogram bins over `times`: (start, width, count), about √n of them, at most 30.
pub fn bins(times: &[f64]) -> Vec<(f64, f64, usize)> {
    if times.is_empty() {
        return Vec::new();
    }
    let lo = times.iter().copied().fold(f64::INFINITY, f64::min);
    let hi = times.iter().copied().fold(f64::NEG_INFINITY, f64::max);
    let n = ((times.len() as f64).sqrt().ceil() as usize).clamp(1, 30);
    let width = ((hi - lo) / n as f64).max(0.1);
    let mut counts = vec![0; n];
    for &t in times {
        let i = (((t - lo) / width) as usize).min(n - 1);
        counts[i] += 1;
    }
    counts
        .into_iter()
        .enumerate()
        .map(|(i, c)| (lo + i as f64 * width, width, c))
        .collect()
}

struct Histogram<'a> {
    name: &'a str,
    times: &'a [f64],
}

impl Figure for Histogram<'_> {
    fn stem(&self) -> &'static str {
        "capture_times"
    }

    fn size(&self) -> (u32, u32) {
        (900, 550)
    }

    fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> DrawResult {
        let bins = bins(self.times);
        let x0 = bins.first().map_or(0.0, |b| b.0);
        let x1 = bins.last().map_or(1.0, |b| b.0 + b.1);
        let top = bins.iter().map(|b| b.2).max().unwrap_or(0).max(1);
        let mut chart = ChartBuilder::on(root)
            .caption(
                format!(
                    "{}: capture time of the {} captured seed(s)",
                    self.name,
                    self.times.len()
                ),
                (SANS, 20),
            )
            .margin(15)
            .x_label_area_size(45)
            .y_label_area_size(55)
            .build_cartesian_2d(x0..x1.max(x0 + 1.0), 0.0..top as f64 * 1.1)
            .s()?;
        chart
            .configure_mesh()
            .x_desc("capture time (s)")
            .y_desc("seeds")
            .y_labels(count_labels(top))
            .y_label_formatter(&count_label)
            .label_style((SANS, 13))
            .draw()
            .s()?;
        let fill = RGBColor(40, 100, 180);
        chart
            .draw_series(bins.iter().map(|&(s, w, c)| {
                Rectangle::new([(s, 0.0), (s + w, c as f64)], fill.mix(0.8).filled())
            }))
            .s()?;
        chart
            .draw_series(
                bins.iter()
                    .map(|&(s, w, c)| Rectangle::new([(s, 0.0), (s + w, c as f64)], BLACK)),
            )
            .s()?;
        Ok(())
    }
}

struct Failures<'a> {
    name: &'a str,
    kinds: &'a [(String, usize)],
}

impl Figure for Failures<'_> {
    fn stem(&self) -> &'static str {
        "failures"
    }

    fn size(&self) -> (u32, u32) {
        (900, 550)
    }

    fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> DrawResult {
        let n = self.kinds.len().max(1);
        let top = self.kinds.iter().map(|k| k.1).max().unwrap_or(0).max(1);
        let mut chart = ChartBuilder::on(root)
            .caption(
                format!("{}: failing seeds by kind of failure", self.name),
                (SANS, 20),
            )
            .margin(15)
            .x_label_area_size(45)
            .y_label_area_size(55)
            .build_cartesian_2d(0.0..n as f64, 0.0..top as f64 * 1.15)
            .s()?;
        chart
            .configure_mesh()
            .disable_x_mesh()
            .disable_x_axis()
            .y_desc("seeds")
            .y_labels(count_labels(top))
            .y_label_formatter(&count_label)
            .label_style((SANS, 13))
            .draw()
            .s()?;
        if self.kinds.is_empty() {
            chart
                .draw_series([Text::new(
                    "no failures".to_string(),
                    (0.4, top as f64 * 0.6),
                    (SANS, 24),
                )])
                .s()?;
        }
        let fill = RGBColor(200, 60, 40);
        for (i, (kind, count)) in self.kinds.iter().enumerate() {
            let x = i as f64;
            let c = *count as f64;
            chart
                .draw_series([Rectangle::new(
                    [(x + 0.15, 0.0), (x + 0.85, c)],
                    fill.mix(0.8).filled(),
                )])
                .s()?;
            chart
                .draw_series([Text::new(
                    format!("{kind} ({count})"),
                    (x + 0.15, c + top as f64 * 0.03),
                    (SANS, 14),
                )])
                .s()?;
        }
        Ok(())
    }
}

/// report.md for the batch: the totals, the pictures, the failures by kind, the failing seeds.
fn markdown(
    dir: &Path,
    summary: &serde_json::Value,
    records: &[SeedRecord],
    kinds: &[(String, usize)],
    pictures: &[(String, [PathBuf; 2])],
) -> String {
    let mut md = String::new();
    let _ = writeln!(
        md,
        "# Batch report: {}\n",
        summary["scenario"].as_str().unwrap_or("?")
    );
    let _ = writeln!(
        md,
        "Drawn by `swarmhunt report` from the batch folder `{}`.\n",
        dir.display()
    );
    totals_table(&mut md, summary, records);
    super::picture_sections(&mut md, pictures);
    kinds_table(&mut md, kinds);
    md.push_str("## Failing seeds\n\n");
    failing_seeds_table(&mut md, dir, summary, records);
    md
}

/// The batch's totals from batch.json: seeds done, successes and rate, captures, errors.
fn totals_table(md: &mut String, summary: &serde_json::Value, records: &[SeedRecord]) {
    let num = |k: &str| summary.get(k).and_then(serde_json::Value::as_f64);
    md.push_str("| | |\n|---|---|\n");
    let done = num("done").unwrap_or(records.len() as f64);
    let _ = writeln!(
        md,
        "| seeds done | {done} of {} |",
        num("seeds").unwrap_or(done)
    );
    let _ = writeln!(md, "| successes | {} |", num("successes").unwrap_or(0.0));
    if let Some(rate) = num("success_rate") {
        let ci = summary["wilson_95"]
            .as_array()
            .and_then(|a| Some((a.first()?.as_f64()?, a.get(1)?.as_f64()?)));
        let ci = ci.map_or(String::new(), |(lo, hi)| {
            format!(
                " (95 % Wilson interval {:.1}–{:.1} %)",
                lo * 100.0,
                hi * 100.0
            )
        });
        let _ = writeln!(md, "| success rate | {:.1} %{ci} |", rate * 100.0);
    }
    let _ = writeln!(md, "| captured | {} |", num("captured").unwrap_or(0.0));
    if let Some(ct) = summary.get("capture_time_s").filter(|v| v.is_object()) {
        let _ = writeln!(
            md,
            "| capture time p50 / p90 | {:.2} s / {:.2} s |",
            ct["p50"].as_f64().unwrap_or(f64::NAN),
            ct["p90"].as_f64().unwrap_or(f64::NAN)
        );
    }
    let _ = writeln!(md, "| errors | {} |", num("errors").unwrap_or(0.0));
    md.push('\n');
}

/// How many failing seeds had each kind of failure; nothing when none failed.
fn kinds_table(md: &mut String, kinds: &[(String, usize)]) {
    if kinds.is_empty() {
        return;
    }
    md.push_str("| kind of failure | seeds |\n|---|---|\n");
    for (k, n) in kinds {
        let _ = writeln!(md, "| {} | {n} |", cell(k));
    }
    md.push('\n');
}

/// One row per failing seed: why, a link to its run folder if the batch kept it, and the
/// command that replays it (from batch.json's failures).
fn failing_seeds_table(
    md: &mut String,
    dir: &Path,
    summary: &serde_json::Value,
    records: &[SeedRecord],
) {
    let failing: Vec<&SeedRecord> = records.iter().filter(|r| !r.success).collect();
    if failing.is_empty() {
        md.push_str("None.\n");
        return;
    }
    let replay: BTreeMap<u64, String> = summary["failures"]
        .as_array()
        .map(|a| {
            a.iter()
                .filter_map(|f| Some((f["seed"].as_u64()?, f["replay"].as_str()?.to_string())))
                .collect()
        })
        .unwrap_or_default();
    md.push_str("| seed | why | run folder | replay |\n|---|---|---|---|\n");
    for r in failing {
        let _ = writeln!(
            md,
            "| {} | {} | {} | {} |",
            r.seed,
            cell(&r.reasons.join("; ")),
            run_folder_link(dir, r.seed),
            replay
                .get(&r.seed)
                .map_or(String::new(), |c| format!("`{}`", cell(c)))
        );
    }
    md.push_str(
        "\nA failing seed's run folder is drawn too with `swarmhunt report <batch>/runs/seed-<S>`.\n",
    );
}

/// A link to a seed's run folder (and to its report if it has one), or `not kept`.
fn run_folder_link(dir: &Path, seed: u64) -> String {
    let folder = run_dir(dir, seed);
    let rel = format!("{}/seed-{seed}", crate::batch::RUNS_DIR);
    if !folder.is_dir() {
        return "not kept".into();
    }
    if folder.join(REPORT_FILE).is_file() {
        format!("[{rel}/]({rel}/) ([report]({rel}/{REPORT_FILE}))")
    } else {
        format!("[{rel}/]({rel}/)")
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn bins_cover_every_time() {
        let times = [10.0, 11.0, 12.5, 20.0];
        let b = bins(&times);
        assert_eq!(b.len(), 2);
        assert_eq!(b.iter().map(|x| x.2).sum::<usize>(), 4);
        assert_eq!(b[0].0, 10.0);
        assert!(bins(&[]).is_empty());
        assert_eq!(bins(&[5.0]).len(), 1);
    }

    #[test]
    fn failure_kinds_drop_the_measured_values() {
        assert_eq!(failure_kind("exposure 0.73 s"), "downwash exposure > 0.5 s");
        assert_eq!(failure_kind("error: boom"), "error");
        assert_eq!(failure_kind("not captured"), "not captured");
    }
}
