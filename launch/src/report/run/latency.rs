//! The latency picture: each hop's latency as a CDF, from latency.json (written only by runs
//! over processes).

use plotters::coord::Shift;
use plotters::prelude::*;

use super::{legend, legend_line};
use crate::report::data::RunData;
use crate::report::draw::{DrawResult, Figure, OrText, SANS, extent, hunter_colour};

/// The CDF of each hop's latency, from latency.json's percentiles (p50, p90, p99, p99.9, max):
/// the file keeps no full histogram, so the curve joins those points.
pub(super) struct Latency<'a> {
    pub(super) run: &'a RunData,
}

/// A hop's CDF points (µs, fraction) from its percentiles; none if it saw nothing.
fn cdf_points(p: &swarmhunt_shared::latency::Percentiles) -> Vec<(f64, f64)> {
    if p.count == 0 {
        return Vec::new();
    }
    [
        (p.p50, 0.5),
        (p.p90, 0.9),
        (p.p99, 0.99),
        (p.p999, 0.999),
        (p.max, 1.0),
    ]
    .into_iter()
    .map(|(v, f)| (v.max(0.01), f))
    .collect()
}

impl Figure for Latency<'_> {
    fn stem(&self) -> &'static str {
        "latency"
    }

    fn size(&self) -> (u32, u32) {
        (1000, 600)
    }

    fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> DrawResult {
        let Some(lat) = &self.run.latency else {
            return Ok(());
        };
        let hops: Vec<(&String, Vec<(f64, f64)>)> = lat
            .hops
            .iter()
            .map(|(name, h)| (name, cdf_points(&h.aggregate)))
            .filter(|(_, p)| !p.is_empty())
            .collect();
        let (lo, hi) = extent(hops.iter().flat_map(|(_, p)| p.iter().map(|q| q.0)));
        let (lo, hi) = if lo.is_finite() {
            (lo / 2.0, (hi * 2.0).max(lo))
        } else {
            (1.0, 10.0)
        };
        let mut chart = ChartBuilder::on(root)
            .caption(
                format!(
                    "{}: latency per hop ({} over {}, {}), CDF through p50/p90/p99/p99.9/max",
                    self.run.name, lat.mode, lat.transport, lat.unit
                ),
                (SANS, 18),
            )
            .margin(15)
            .x_label_area_size(45)
            .y_label_area_size(60)
            .build_cartesian_2d((lo..hi).log_scale(), 0.45..1.01)
            .s()?;
        chart
            .configure_mesh()
            .x_desc("latency (µs, log)")
            .y_desc("fraction of messages ≤ x")
            .label_style((SANS, 13))
            .draw()
            .s()?;
        let n = hops.len();
        for (i, (name, points)) in hops.into_iter().enumerate() {
            let c = hunter_colour(i, n);
            chart
                .draw_series(LineSeries::new(points.clone(), c.stroke_width(2)))
                .s()?
                .label(name.clone())
                .legend(legend_line(c));
            chart
                .draw_series(points.into_iter().map(|p| Circle::new(p, 3, c.filled())))
                .s()?;
        }
        legend(&mut chart, SeriesLabelPosition::LowerRight)
    }
}
