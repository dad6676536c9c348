//! The report of one run folder: the paths in 3D and from above and the side, each hunter's
//! distance to its vertex, the downwash on each UAV, the latency per hop, and report.md.
//!
//! This file holds [`report`] and the [`Scene`] every picture is drawn from. One picture per
//! file: [`paths`] (3D, top and side views), [`distance`] (distance to the vertex),
//! [`downwash`], [`latency`]; [`marks`] the events drawn as vertical lines on the time
//! pictures, and [`markdown`] the text of report.md.

mod distance;
mod downwash;
mod latency;
mod markdown;
mod marks;
mod paths;

use std::path::{Path, PathBuf};

use plotters::coord::types::RangedCoordf64;
use plotters::prelude::*;

use super::data::{RunData, Shape, Track, read_run};
use super::draw::{DrawResult, OrText, SANS, TARGET, hunter_colour, padded, render};
use super::geometry::{self, Formation};
use super::{REPORT_FILE, ReportError, Written, pictures_dir};
use distance::VertexDistance;
use downwash::Downwash;
use latency::Latency;
use paths::{Plane, View3d};

/// Paths are thinned to at most this many points per line: more are not visible.
const MAX_POINTS: usize = 4000;

/// Writes the report of the run folder `dir`.
pub fn report(dir: &Path) -> Result<Written, ReportError> {
    let run = read_run(dir)?;
    let out = pictures_dir(dir)?;
    let scene = Scene::new(&run);
    let mut pictures: Vec<(String, [PathBuf; 2])> = Vec::new();
    let mut add = |title: &str, files: [PathBuf; 2]| pictures.push((title.to_string(), files));
    add("3D view", render(&out, &View3d { scene: &scene })?);
    add(
        "Top view (xy)",
        render(
            &out,
            &Plane {
                scene: &scene,
                side: false,
            },
        )?,
    );
    add(
        "Side view (xz)",
        render(
            &out,
            &Plane {
                scene: &scene,
                side: true,
            },
        )?,
    );
    add(
        "Distance to the vertex",
        render(&out, &VertexDistance { scene: &scene })?,
    );
    add("Downwash", render(&out, &Downwash { scene: &scene })?);
    if run.latency.is_some() {
        add("Latency per hop", render(&out, &Latency { run: &run })?);
    }
    let page = dir.join(REPORT_FILE);
    std::fs::write(&page, markdown::markdown(&scene, &pictures, dir))
        .map_err(|e| ReportError::write(&page, e))?;
    Ok(Written {
        page,
        pictures: pictures.into_iter().flat_map(|(_, f)| f).collect(),
        warnings: run.warnings.clone(),
    })
}

/// A formation drawn around the target: vertices, edges (pairs of vertex indices), shape name.
type Polyhedron = (Vec<[f64; 3]>, Vec<(usize, usize)>, String);

/// The 2D chart of the top and side views and the time pictures: f64 on both axes.
type Chart2d<'a, DB> = ChartContext<'a, DB, Cartesian2d<RangedCoordf64, RangedCoordf64>>;

/// The run with what every picture needs worked out once.
struct Scene<'a> {
    run: &'a RunData,
    formations: Vec<Formation>,
    capture: Option<f64>,
    /// When the obstacles and the formation are drawn: the capture, else the end.
    at: f64,
    /// The formation at `at` around the target: vertices, edges, shape.
    polyhedron: Option<Polyhedron>,
    hunters: usize,
}

impl<'a> Scene<'a> {
    fn new(run: &'a RunData) -> Self {
        let formations = geometry::formations(&run.events);
        let capture = run.capture_time_s();
        let at = capture.unwrap_or_else(|| run.end_time_s());
        let polyhedron = geometry::in_force(&formations, at).and_then(|f| {
            let v = geometry::vertices(f, run.target()?.at(at)?);
            let e = geometry::edges(&v);
            Some((v, e, f.shape.clone()))
        });
        Self {
            hunters: run.hunters().count(),
            run,
            formations,
            capture,
            at,
            polyhedron,
        }
    }

    fn colour(&self, i: usize, track: &Track) -> RGBColor {
        if track.is_target {
            TARGET
        } else {
            hunter_colour(i, self.hunters)
        }
    }

    /// The space every path and obstacle is in: x, y, z extents.
    fn extents(&self) -> [(f64, f64); 3] {
        let mut out = [(f64::INFINITY, f64::NEG_INFINITY); 3];
        let mut grow = |a: usize, lo: f64, hi: f64| {
            out[a] = (out[a].0.min(lo), out[a].1.max(hi));
        };
        for t in &self.run.tracks {
            for p in &t.p {
                for (a, v) in p.iter().enumerate() {
                    grow(a, *v, *v);
                }
            }
        }
        for o in &self.run.obstacles {
            let p = o.at(self.at);
            let r = o.radius_m;
            grow(0, p[0] - r, p[0] + r);
            grow(1, p[1] - r, p[1] + r);
            match o.shape {
                Shape::Cylinder { height_m } => grow(2, 0.0, height_m),
                Shape::Sphere => grow(2, p[2] - r, p[2] + r),
            }
        }
        grow(2, 0.0, 0.0);
        out
    }

    /// Equal spans for x and y (so circles look round from above), z from the ground.
    fn ranges(&self) -> [std::ops::Range<f64>; 3] {
        let [x, y, z] = self.extents();
        let span = (x.1 - x.0).max(y.1 - y.0).max(1.0);
        let xr = padded(x.0, x.1, 0.0, span);
        let yr = padded(y.0, y.1, 0.0, span);
        let pad = 0.05 * span;
        [
            xr.start - pad..xr.end + pad,
            yr.start - pad..yr.end + pad,
            z.0.min(0.0)..(z.1 * 1.1).max(1.0),
        ]
    }
}

/// Every `k`-th point so a line has at most [`MAX_POINTS`], always with the last.
fn thin<T: Copy>(points: &[T]) -> Vec<T> {
    let k = points.len().div_ceil(MAX_POINTS).max(1);
    let mut out: Vec<T> = points.iter().step_by(k).copied().collect();
    if let Some(&last) = points.last()
        && !(points.len() - 1).is_multiple_of(k)
    {
        out.push(last);
    }
    out
}

/// A legend row's sample: a short line in the series' colour.
fn legend_line(c: RGBColor) -> impl Fn((i32, i32)) -> PathElement<(i32, i32)> {
    move |(x, y)| PathElement::new(vec![(x, y), (x + 18, y)], c.stroke_width(2))
}

/// The legend box, drawn last on every run picture (one style for all of them).
fn legend<'a, DB: DrawingBackend + 'a, CT: CoordTranslate>(
    chart: &mut ChartContext<'a, DB, CT>,
    position: SeriesLabelPosition,
) -> DrawResult {
    chart
        .configure_series_labels()
        .label_font((SANS, 13))
        .background_style(WHITE.mix(0.85))
        .border_style(BLACK)
        .position(position)
        .draw()
        .s()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn thinning_keeps_the_ends() {
        let v: Vec<usize> = (0..10_001).collect();
        let t = thin(&v);
        assert!(t.len() <= MAX_POINTS + 1);
        assert_eq!(t.first(), Some(&0));
        assert_eq!(t.last(), Some(&10_000));
        assert_eq!(thin(&[1, 2, 3]), vec![1, 2, 3]);
    }
}
