//! The report of a sweep folder: the success rate against the swept value with its 95 % Wilson
//! interval, and a table of every value linking to its batch folder. The rows are derived from
//! the batch folders' records again, so the report (and sweep.csv, sweep.json, which it
//! rewrites) is up to date even after a sweep was killed mid-batch.

use std::fmt::Write as _;
use std::path::{Path, PathBuf};

use plotters::coord::Shift;
use plotters::prelude::*;

use super::draw::{DrawResult, Figure, OrText, SANS, extent, padded, render};
use super::{REPORT_FILE, ReportError, Written, cell, pictures_dir};
use crate::sweep::{self, Row, SweepPlan, SweepReport};

/// The success rate a family is held to (SPEC §12, issue 29's breaking points): a grey line.
const TARGET_RATE: f64 = 0.98;

/// Writes the report of the sweep folder `dir` (and brings sweep.csv and sweep.json up to date).
pub fn report(dir: &Path) -> Result<Written, ReportError> {
    let json = dir.join(sweep::JSON_FILE);
    let plan = SweepPlan::recorded(dir).map_err(|reason| ReportError::bad(&json, reason))?;
    let rows = sweep::read_rows(dir, &plan);
    let doc = SweepReport::new(&plan, rows);
    doc.write(dir).map_err(|e| ReportError::write(&json, e))?;
    let out = pictures_dir(dir)?;
    let pictures = vec![(
        format!("Success rate against {}", plan.key.param),
        render(
            &out,
            &SuccessRate {
                name: &doc.scenario,
                param: &doc.param,
                rows: &doc.rows,
                numeric: plan.numbers(),
            },
        )?,
    )];
    let page = dir.join(REPORT_FILE);
    std::fs::write(&page, markdown(dir, &doc, &pictures))
        .map_err(|e| ReportError::write(&page, e))?;
    Ok(Written {
        page,
        pictures: pictures.into_iter().flat_map(|(_, f)| f).collect(),
        warnings: Vec::new(),
    })
}

struct SuccessRate<'a> {
    name: &'a str,
    param: &'a str,
    rows: &'a [Row],
    /// Each row's value as a number, when every value is one: the x axis is then numeric.
    numeric: Option<Vec<f64>>,
}

/// Draws the rows with runs on `$chart` at x positions `$x(i)`: the interval as a bar with
/// caps, the rate as a dot, joined by a line in the order of `$order(i)` if `$join` (numbers;
/// kinds have no order to join them in); the 98 % line from `$ends.0` to `$ends.1`.
macro_rules! draw_rates {
    ($chart:expr, $rows:expr, $x:expr, $order:expr, $join:expr, $ends:expr) => {{
        let chart = $chart;
        let x = $x;
        let order = $order;
        let blue = RGBColor(40, 100, 180);
        let mut ran: Vec<(usize, &Row)> = $rows
            .iter()
            .enumerate()
            .filter(|(_, r)| r.runs > 0)
            .collect();
        ran.sort_by(|a, b| order(a.0).total_cmp(&order(b.0)));
        let pct = |v: f64| 100.0 * v;
        chart
            .draw_series([PathElement::new(
                vec![($ends.0, pct(TARGET_RATE)), ($ends.1, pct(TARGET_RATE))],
                RGBColor(210, 100, 40).stroke_width(1),
            )])
            .s()?
            .label(format!("{:.0} %", pct(TARGET_RATE)))
            .legend(|(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], RGBColor(210, 100, 40)));
        for (i, r) in &ran {
            let (lo, hi) = (pct(r.wilson_95[0]), pct(r.wilson_95[1]));
            let style = blue.stroke_width(2);
            chart
                .draw_series([PathElement::new(vec![(x(*i), lo), (x(*i), hi)], style)])
                .s()?;
            for end in [lo, hi] {
                chart
                    .draw_series([EmptyElement::at((x(*i), end))
                        + PathElement::new(vec![(-6, 0), (6, 0)], style)])
                    .s()?;
            }
        }
        let line: Vec<_> = ran
            .iter()
            .map(|(i, r)| (x(*i), pct(r.success_rate.unwrap_or(0.0))))
            .collect();
        let joined = if $join { line.clone() } else { Vec::new() };
        chart
            .draw_series(LineSeries::new(joined, blue.stroke_width(2)))
            .s()?
            .label("success rate, 95 % Wilson interval")
            .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], blue));
        chart
            .draw_series(line.into_iter().map(|p| Circle::new(p, 4, blue.filled())))
            .s()?;
        chart
            .configure_series_labels()
            .position(SeriesLabelPosition::LowerLeft)
            .background_style(WHITE.mix(0.85))
            .border_style(BLACK)
            .label_font((SANS, 13))
            .draw()
            .s()?;
    }};
}

impl Figure for SuccessRate<'_> {
    fn stem(&self) -> &'static str {
        "success_rate"
    }

    fn size(&self) -> (u32, u32) {
        (900, 550)
    }

    fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> DrawResult {
        let caption = format!("{}: success rate against {}", self.name, self.param);
        let y = 0.0..105.0;
        let mut builder = ChartBuilder::on(root);
        builder
            .caption(caption, (SANS, 20))
            .margin(15)
            .x_label_area_size(45)
            .y_label_area_size(55);
        match &self.numeric {
            Some(xs) => {
                let (lo, hi) = extent(xs.iter().copied());
                // One value: a span around it, so its dot is not on the frame.
                let range = if hi > lo {
                    padded(lo, hi, 0.06, 0.0)
                } else {
                    padded(lo, hi, 0.0, lo.abs().max(1.0))
                };
                let mut chart = builder.build_cartesian_2d(range.clone(), y).s()?;
                chart
                    .configure_mesh()
                    .x_desc(self.param)
                    .y_desc("success rate (%)")
                    .y_label_formatter(&|v| format!("{v:.0}"))
                    .label_style((SANS, 13))
                    .draw()
                    .s()?;
                draw_rates!(
                    &mut chart,
                    self.rows,
                    |i: usize| xs[i],
                    |i: usize| xs[i],
                    true,
                    (range.start, range.end)
                );
            }
            None => {
                // A discrete range holds its end: 0..n-1 is n slots.
                let last = self.rows.len().max(1) as i32 - 1;
                let names: Vec<String> = self.rows.iter().map(|r| r.value.clone()).collect();
                let mut chart = builder
                    .build_cartesian_2d((0..last).into_segmented(), y)
                    .s()?;
                chart
                    .configure_mesh()
                    .disable_x_mesh()
                    .x_desc(self.param)
                    .y_desc("success rate (%)")
                    .y_label_formatter(&|v| format!("{v:.0}"))
                    .x_labels(self.rows.len().max(1))
                    .x_label_formatter(&|v| match v {
                        SegmentValue::CenterOf(i) => usize::try_from(*i)
                            .ok()
                            .and_then(|i| names.get(i))
                            .cloned()
                            .unwrap_or_default(),
                        _ => String::new(),
                    })
                    .label_style((SANS, 13))
                    .draw()
                    .s()?;
                draw_rates!(
                    &mut chart,
                    self.rows,
                    |i: usize| SegmentValue::CenterOf(i as i32),
                    |i: usize| i as f64,
                    false,
                    (SegmentValue::Exact(0), SegmentValue::<i32>::Last)
                );
            }
        }
        Ok(())
    }
}

fn markdown(dir: &Path, doc: &SweepReport, pictures: &[(String, [PathBuf; 2])]) -> String {
    let mut md = String::new();
    let _ = writeln!(
        md,
        "# Sweep report: {} against {}\n",
        doc.scenario, doc.param
    );
    let _ = writeln!(
        md,
        "Drawn by `swarmhunt report` from the sweep folder `{}`: {} value(s) of `{}`, seeds {}–{} \
         each{}.\n",
        dir.display(),
        doc.values.len(),
        doc.param,
        doc.first_seed,
        doc.first_seed + doc.seeds.saturating_sub(1),
        if doc.args.set.is_empty() {
            String::new()
        } else {
            let set: Vec<String> = doc
                .args
                .set
                .iter()
                .map(|o| format!("`--set {o}`"))
                .collect();
            format!(", with {}", set.join(" "))
        }
    );
    super::picture_sections(&mut md, pictures);
    md.push_str(
        "| value | runs | successes | success rate (95 % Wilson interval) | hunter collisions | \
         capture p50 / p90 | exposure max | batch |\n|---|---|---|---|---|---|---|---|\n",
    );
    for r in &doc.rows {
        let rate = r.success_rate.map_or("-".to_string(), |rate| {
            format!(
                "{:.1} % ({:.1}–{:.1} %)",
                100.0 * rate,
                100.0 * r.wilson_95[0],
                100.0 * r.wilson_95[1]
            )
        });
        let capture = r.capture_time_s.as_ref().map_or("-".to_string(), |p| {
            format!("{:.2} s / {:.2} s", p.p50, p.p90)
        });
        let exposure = r
            .exposure_s_max
            .map_or("-".to_string(), |e| format!("{e:.2} s"));
        let folder = dir.join(&r.batch_dir);
        let link = if folder.join(REPORT_FILE).is_file() {
            format!("[{0}/]({0}/) ([report]({0}/{REPORT_FILE}))", r.batch_dir)
        } else {
            format!("[{0}/]({0}/)", r.batch_dir)
        };
        let _ = writeln!(
            md,
            "| {} | {} | {} | {rate} | {} | {capture} | {exposure} | {} |",
            cell(&r.value),
            r.runs,
            r.successes,
            r.collisions_hunter,
            cell(&link)
        );
    }
    md.push_str(
        "\nEach value's batch folder is a batch folder: `swarmhunt report <sweep>/<value folder>` \
         draws its capture times and failing seeds.\n",
    );
    md
}
