//! The downwash picture: the vertical acceleration each UAV's neighbours' downwash gives it
//! over time, with the tolerance and the capture.

use plotters::coord::Shift;
use plotters::prelude::*;

use super::marks::{Mark, draw_marks, marks, time_chart};
use super::{Scene, legend, legend_line, thin};
use crate::report::draw::{DrawResult, Figure, OrText, extent};

/// The downwash acceleration on each UAV, with the tolerance.
pub(super) struct Downwash<'a> {
    pub(super) scene: &'a Scene<'a>,
}

impl Figure for Downwash<'_> {
    fn stem(&self) -> &'static str {
        "downwash"
    }

    fn size(&self) -> (u32, u32) {
        (1100, 600)
    }

    fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> DrawResult {
        let s = self.scene;
        let tol = s.run.tolerance_mps2;
        let (lo, hi) = extent(
            s.run
                .tracks
                .iter()
                .flat_map(|t| t.downwash_az.iter().copied())
                .chain(tol.map(|v| -v)),
        );
        let lo = if lo.is_finite() { lo.min(-0.1) } else { -1.0 };
        let hi = if hi.is_finite() { hi.max(0.0) } else { 0.0 };
        let span = hi - lo;
        let y = lo - 0.05 * span..hi + 0.05 * span;
        let end = s.run.end_time_s();
        let mut chart = time_chart(
            root,
            format!("{}: downwash acceleration on each UAV", s.run.name),
            end,
            y.clone(),
            "downwash a_z (m/s²)",
        )?;
        for (i, t) in s.run.tracks.iter().enumerate() {
            let c = s.colour(i, t);
            let points: Vec<(f64, f64)> =
                t.t.iter()
                    .copied()
                    .zip(t.downwash_az.iter().copied())
                    .collect();
            chart
                .draw_series(LineSeries::new(thin(&points), c.stroke_width(1)))
                .s()?
                .label(t.name.clone())
                .legend(legend_line(c));
        }
        if let Some(tol) = tol {
            let ink = BLACK.stroke_width(2);
            chart
                .draw_series(LineSeries::new([(0.0, -tol), (end.max(1.0), -tol)], ink))
                .s()?
                .label(format!("tolerance −{tol} m/s²"))
                .legend(legend_line(BLACK));
        }
        draw_marks(
            &mut chart,
            &marks(&s.run.events, s.capture)
                .into_iter()
                .filter(|(_, m)| *m == Mark::Capture)
                .collect::<Vec<_>>(),
            (y.start, y.end),
        )?;
        legend(&mut chart, SeriesLabelPosition::LowerRight)
    }
}
