//! The events drawn as vertical lines on the time pictures (kills, exits, respawns, the
//! capture, ...), and the time-axis chart those pictures share.

use plotters::coord::Shift;
use plotters::prelude::*;
use swarmhunt_shared::runfolder::{EventRecord, RunEvent};

use super::Chart2d;
use crate::report::draw::{DrawResult, OrText, SANS};

/// A kind of event marked on the time lines.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(super) enum Mark {
    Capture,
    Kill,
    Exit,
    Hang,
    Respawn,
    Reformation,
    Collision,
}

impl Mark {
    const ALL: [Mark; 7] = [
        Mark::Capture,
        Mark::Kill,
        Mark::Exit,
        Mark::Hang,
        Mark::Respawn,
        Mark::Reformation,
        Mark::Collision,
    ];

    fn label(self) -> &'static str {
        match self {
            Mark::Capture => "capture",
            Mark::Kill => "kill",
            Mark::Exit => "process exit",
            Mark::Hang => "hang",
            Mark::Respawn => "respawn",
            Mark::Reformation => "re-formation",
            Mark::Collision => "collision",
        }
    }

    fn colour(self) -> RGBAColor {
        match self {
            Mark::Capture => BLACK.mix(1.0),
            Mark::Kill => RGBColor(200, 0, 0).mix(0.8),
            Mark::Exit => RGBColor(120, 0, 0).mix(0.8),
            Mark::Hang => RGBColor(130, 0, 160).mix(0.8),
            Mark::Respawn => RGBColor(0, 140, 60).mix(0.8),
            Mark::Reformation => RGBColor(110, 110, 110).mix(0.6),
            Mark::Collision => RGBColor(240, 140, 0).mix(0.9),
        }
    }
}

/// The events worth a vertical line: (time, kind). The first assignment forms the team; each
/// later one is a re-formation.
pub(super) fn marks(events: &[EventRecord], capture: Option<f64>) -> Vec<(f64, Mark)> {
    let mut out: Vec<(f64, Mark)> = capture.map(|t| (t, Mark::Capture)).into_iter().collect();
    let mut assignments = 0;
    for e in events {
        let mark = match e.event {
            RunEvent::Kill { .. } => Mark::Kill,
            RunEvent::Exit { .. } => Mark::Exit,
            RunEvent::Hang { .. } => Mark::Hang,
            RunEvent::Respawn { .. } => Mark::Respawn,
            RunEvent::Collision(_) => Mark::Collision,
            RunEvent::Assignment { .. } => {
                assignments += 1;
                if assignments == 1 {
                    continue;
                }
                Mark::Reformation
            }
            _ => continue,
        };
        out.push((e.t, mark));
    }
    out
}

/// Vertical lines at the events over `y`, with one legend row per kind present.
pub(super) fn draw_marks<DB: DrawingBackend>(
    chart: &mut Chart2d<'_, DB>,
    marks: &[(f64, Mark)],
    y: (f64, f64),
) -> DrawResult {
    for kind in Mark::ALL {
        let times: Vec<f64> = marks
            .iter()
            .filter(|(_, m)| *m == kind)
            .map(|(t, _)| *t)
            .collect();
        if times.is_empty() {
            continue;
        }
        let c = kind.colour();
        let width = if kind == Mark::Capture { 2 } else { 1 };
        let lines = times
            .into_iter()
            .map(move |t| PathElement::new(vec![(t, y.0), (t, y.1)], c.stroke_width(width)));
        chart
            .draw_series(lines)
            .s()?
            .label(kind.label())
            .legend(move |(x, yy)| PathElement::new(vec![(x + 9, yy - 6), (x + 9, yy + 6)], c));
    }
    Ok(())
}

/// A chart with time (s) across, from 0 to the end of the run (at least 1 s), and `y` up.
pub(super) fn time_chart<'a, DB: DrawingBackend>(
    root: &'a DrawingArea<DB, Shift>,
    title: String,
    end: f64,
    y: std::ops::Range<f64>,
    y_desc: &str,
) -> Result<Chart2d<'a, DB>, String> {
    let mut chart = ChartBuilder::on(root)
        .caption(title, (SANS, 20))
        .margin(15)
        .x_label_area_size(45)
        .y_label_area_size(60)
        .build_cartesian_2d(0.0..end.max(1.0), y)
        .s()?;
    chart
        .configure_mesh()
        .x_desc("t (s)")
        .y_desc(y_desc)
        .label_style((SANS, 13))
        .draw()
        .s()?;
    Ok(chart)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_first_assignment_is_no_reformation() {
        let a = |t: f64| EventRecord {
            t,
            wall_s: 0.0,
            event: RunEvent::Assignment {
                epoch: 0,
                live: vec![],
                shape: "single".into(),
                radius_m: 1.0,
                offsets: vec![],
            },
        };
        let m = marks(&[a(0.0), a(3.0)], Some(9.0));
        assert_eq!(m, vec![(9.0, Mark::Capture), (3.0, Mark::Reformation)]);
    }
}
