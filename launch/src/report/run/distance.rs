//! The distance picture: each hunter's distance to its vertex over time, with the capture
//! tolerance and the events, and what report.md says it measures (the judged vertex from
//! vertices.csv, or the raw vertex of an older run folder).

use plotters::coord::Shift;
use plotters::prelude::*;

use super::marks::{draw_marks, marks, time_chart};
use super::{Scene, legend, legend_line, thin};
use crate::report::data::{RunData, Track};
use crate::report::draw::{DrawResult, Figure, OrText, extent};
use crate::report::geometry::{self, Formation};

/// One hunter's distance to its vertex over time: (its colour index, its track, (t, m)).
type DistanceSeries<'a> = (usize, &'a Track, Vec<(f64, f64)>);

/// Which vertex the distance plot measures against.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum VertexSource {
    /// vertices.csv: the holdable vertex the capture check judged, so the plot and the capture
    /// tolerance speak of the same distance.
    Judged,
    /// An older run folder without vertices.csv: `target + offset` of the assignment in force,
    /// which near the floor or an obstacle is not where the hunter is asked to be.
    Raw,
}

impl VertexSource {
    fn title(self, run: &str) -> String {
        match self {
            VertexSource::Judged => {
                format!("{run}: each hunter's distance to the vertex the capture check judges")
            }
            VertexSource::Raw => format!(
                "{run}: each hunter's distance to its raw vertex (target + offset, no vertices.csv)"
            ),
        }
    }
}

/// Each hunter's distance to its vertex over time, from vertices.csv if the run has it, else
/// worked out from the assignments (see [`VertexSource`]).
fn distance_series<'a>(
    run: &'a RunData,
    formations: &[Formation],
) -> (Vec<DistanceSeries<'a>>, VertexSource) {
    let hunters = run.tracks.iter().enumerate().filter(|(_, t)| !t.is_target);
    match (&run.judged, run.target()) {
        (Some(judged), _) => (
            hunters
                .map(|(i, t)| (i, t, judged.get(&t.name).cloned().unwrap_or_default()))
                .collect(),
            VertexSource::Judged,
        ),
        (None, Some(target)) => (
            hunters
                .map(|(i, t)| (i, t, geometry::vertex_distance(t, target, formations)))
                .collect(),
            VertexSource::Raw,
        ),
        (None, None) => (Vec::new(), VertexSource::Raw),
    }
}

/// Each hunter's distance to its vertex, with the capture tolerance and the events.
pub(super) struct VertexDistance<'a> {
    pub(super) scene: &'a Scene<'a>,
}

impl Figure for VertexDistance<'_> {
    fn stem(&self) -> &'static str {
        "vertex_distance"
    }

    fn size(&self) -> (u32, u32) {
        (1100, 600)
    }

    fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> DrawResult {
        let s = self.scene;
        let (series, source) = distance_series(s.run, &s.formations);
        let tol = s.run.capture_tolerance_m;
        let (_, hi) = extent(
            series
                .iter()
                .flat_map(|(_, _, d)| d.iter().map(|p| p.1))
                .chain(tol.map(|v| 1.2 * v)),
        );
        let top = if hi.is_finite() { hi * 1.05 } else { 1.0 }.max(0.5);
        let end = s.run.end_time_s();
        let mut chart = time_chart(
            root,
            source.title(&s.run.name),
            end,
            0.0..top,
            "distance (m)",
        )?;
        for (i, t, d) in &series {
            let c = s.colour(*i, t);
            chart
                .draw_series(LineSeries::new(thin(d), c.stroke_width(2)))
                .s()?
                .label(t.name.clone())
                .legend(legend_line(c));
        }
        if let Some(tol) = tol {
            let ink = BLACK.stroke_width(2);
            chart
                .draw_series(LineSeries::new([(0.0, tol), (end.max(1.0), tol)], ink))
                .s()?
                .label(format!("capture tolerance {tol} m"))
                .legend(legend_line(BLACK));
        }
        draw_marks(&mut chart, &marks(&s.run.events, s.capture), (0.0, top))?;
        legend(&mut chart, SeriesLabelPosition::UpperRight)
    }
}

/// What report.md says the distance plot measures.
pub(super) fn distance_note(judged: bool) -> &'static str {
    if judged {
        "The distance to the vertex is measured against the vertex the capture check judged each \
         hunter against (vertices.csv): the formation moved into the flyable box, then each vertex \
         pushed clear of the obstacles and the target's wake on its hunter's side. Only ticks \
         the capture check judged have points: a formation in force, every live hunter flown by \
         its process and the target flying.\n\n"
    } else {
        "This run folder has no vertices.csv (an older run): the distance to the vertex is \
         measured against the raw vertex, the target plus the offset of the assignment in force, \
         not the holdable vertex the capture check judges; near the floor or an obstacle a \
         hunter on its vertex can show a metre or more off.\n\n"
    }
}

#[cfg(test)]
mod tests {
    use std::collections::BTreeMap;

    use swarmhunt_shared::runfolder::{EventRecord, RunEvent};

    use super::*;

    /// A hunter 1 m beside a target at the origin, on two ticks, with the raw vertex 1 m under
    /// the target.
    fn beside_the_target(judged: Option<BTreeMap<String, Vec<(f64, f64)>>>) -> RunData {
        let track = |name: &str, is_target: bool, p: [f64; 3]| Track {
            name: name.into(),
            is_target,
            tick: vec![0, 1],
            t: vec![0.0, 0.1],
            p: vec![p, p],
            downwash_az: vec![0.0, 0.0],
        };
        RunData {
            name: "t".into(),
            tracks: vec![
                track("hunter-0", false, [1.0, 0.0, 0.0]),
                track("target", true, [0.0; 3]),
            ],
            obstacles: Vec::new(),
            events: vec![EventRecord {
                t: 0.0,
                wall_s: 0.0,
                event: RunEvent::Assignment {
                    epoch: 1,
                    live: vec!["hunter-0".into()],
                    shape: "single".into(),
                    radius_m: 1.0,
                    offsets: vec![vec![0.0, 0.0, -1.0]],
                },
            }],
            summary: None,
            latency: None,
            judged,
            tolerance_mps2: None,
            capture_tolerance_m: Some(0.5),
            skipped_lines: 0,
            warnings: Vec::new(),
        }
    }

    #[test]
    fn the_distance_plot_uses_the_judged_vertices_when_the_run_has_them() {
        let judged = BTreeMap::from([("hunter-0".to_string(), vec![(0.1, 0.02)])]);
        let run = beside_the_target(Some(judged));
        let formations = geometry::formations(&run.events);
        let (series, source) = distance_series(&run, &formations);
        assert_eq!(source, VertexSource::Judged);
        assert_eq!(series.len(), 1);
        assert_eq!(series[0].1.name, "hunter-0");
        assert_eq!(series[0].2, vec![(0.1, 0.02)]);
        assert!(source.title("t").contains("the capture check judges"));
        assert!(distance_note(true).contains("vertices.csv"));
    }

    #[test]
    fn without_vertices_csv_the_distance_plot_says_it_measures_the_raw_vertex() {
        let run = beside_the_target(None);
        let formations = geometry::formations(&run.events);
        let (series, source) = distance_series(&run, &formations);
        assert_eq!(source, VertexSource::Raw);
        let raw = 2f64.sqrt();
        assert_eq!(series[0].2, vec![(0.0, raw), (0.1, raw)]);
        assert!(source.title("t").contains("raw vertex"));
        assert!(distance_note(false).contains("raw vertex"));
    }
}
