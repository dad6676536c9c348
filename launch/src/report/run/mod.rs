//! The report of one run folder: the paths in 3D and from above and the side, each hunter's
//! distance to its vertex, the downwash on each UAV, the latency per hop, and report.md.

use std::fmt::Write as _;
use std::path::{Path, PathBuf};

use plotters::coord::Shift;
use plotters::coord::types::RangedCoordf64;
use plotters::prelude::*;
use swarmhunt_shared::runfolder::{EventRecord, RunEvent};

use super::data::{ObstacleTrack, RunData, Shape, Track, read_run};
use super::draw::{
    DrawResult, Figure, OrText, SANS, TARGET, extent, hunter_colour, padded, render,
};
use super::geometry::{self, Formation};
use super::{REPORT_FILE, ReportError, Written, cell, pictures_dir};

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
    std::fs::write(&page, markdown(&scene, &pictures, dir))
        .map_err(|e| ReportError::write(&page, e))?;
    Ok(Written {
        page,
        pictures: pictures.into_iter().flat_map(|(_, f)| f).collect(),
        warnings: run.warnings.clone(),
    })
}

/// A formation drawn around the target: vertices, edges (pairs of vertex indices), shape name.
type Polyhedron = (Vec<[f64; 3]>, Vec<(usize, usize)>, String);

/// One hunter's distance to its vertex over time: (its colour index, its track, (t, m)).
type DistanceSeries<'a> = (usize, &'a Track, Vec<(f64, f64)>);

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

/// World (x, y, z) to plotters' 3D axes, whose second axis is the vertical one.
fn up(p: [f64; 3]) -> (f64, f64, f64) {
    (p[0], p[2], p[1])
}

/// Points around a horizontal circle.
fn ring(c: [f64; 3], r: f64, z: f64) -> Vec<[f64; 3]> {
    (0..=32)
        .map(|k| {
            let a = k as f64 / 32.0 * std::f64::consts::TAU;
            [c[0] + r * a.cos(), c[1] + r * a.sin(), z]
        })
        .collect()
}

/// The wireframe of an obstacle at place `p`: lines of points.
fn obstacle_lines(o: &ObstacleTrack, p: [f64; 3]) -> Vec<Vec<[f64; 3]>> {
    let r = o.radius_m;
    match o.shape {
        Shape::Cylinder { height_m } => {
            let mut lines = vec![ring(p, r, 0.0), ring(p, r, height_m)];
            for k in 0..8 {
                let a = k as f64 / 8.0 * std::f64::consts::TAU;
                let (x, y) = (p[0] + r * a.cos(), p[1] + r * a.sin());
                lines.push(vec![[x, y, 0.0], [x, y, height_m]]);
            }
            lines
        }
        Shape::Sphere => {
            let great = |f: &dyn Fn(f64) -> [f64; 3]| -> Vec<[f64; 3]> {
                (0..=32)
                    .map(|k| f(k as f64 / 32.0 * std::f64::consts::TAU))
                    .collect()
            };
            vec![
                great(&|a| [p[0] + r * a.cos(), p[1] + r * a.sin(), p[2]]),
                great(&|a| [p[0] + r * a.cos(), p[1], p[2] + r * a.sin()]),
                great(&|a| [p[0], p[1] + r * a.cos(), p[2] + r * a.sin()]),
            ]
        }
    }
}

/// Legend rows for the start (dot) and end (cross) markers, on a 2D or a 3D chart (a macro:
/// the element's coordinate type differs).
macro_rules! markers_legend {
    ($chart:expr, $coord:ty) => {{
        $chart
            .draw_series(std::iter::empty::<Circle<$coord, i32>>())
            .s()?
            .label("start")
            .legend(|(x, y)| Circle::new((x + 9, y), 4, BLACK.filled()));
        $chart
            .draw_series(std::iter::empty::<Circle<$coord, i32>>())
            .s()?
            .label("end")
            .legend(|(x, y)| Cross::new((x + 9, y), 5, BLACK.stroke_width(2)));
    }};
}

const OBSTACLE: RGBColor = RGBColor(120, 120, 120);

fn legend_line(c: RGBColor) -> impl Fn((i32, i32)) -> PathElement<(i32, i32)> {
    move |(x, y)| PathElement::new(vec![(x, y), (x + 18, y)], c.stroke_width(2))
}

fn caption_time(scene: &Scene<'_>) -> String {
    match scene.capture {
        Some(t) => format!("at capture, t = {t:.1} s"),
        None => format!("not captured; at the end, t = {:.1} s", scene.at),
    }
}

/// The paths in 3D, as in the paper's Figs. 15–21.
struct View3d<'a> {
    scene: &'a Scene<'a>,
}

impl Figure for View3d<'_> {
    fn stem(&self) -> &'static str {
        "view3d"
    }

    fn size(&self) -> (u32, u32) {
        (1100, 850)
    }

    fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> DrawResult {
        let s = self.scene;
        let [xr, yr, zr] = s.ranges();
        let title = format!(
            "{}: paths, obstacles and formation {} (vertical axis z, m)",
            s.run.name,
            caption_time(s)
        );
        let mut chart = ChartBuilder::on(root)
            .caption(title, (SANS, 20))
            .margin(20)
            .build_cartesian_3d(xr, zr, yr)
            .s()?;
        chart.with_projection(|mut pb| {
            pb.yaw = 0.65;
            pb.pitch = 0.45;
            pb.scale = 0.85;
            pb.into_matrix()
        });
        chart.configure_axes().label_style((SANS, 13)).draw().s()?;
        for o in &s.run.obstacles {
            for line in obstacle_lines(o, o.at(s.at)) {
                chart
                    .draw_series(LineSeries::new(line.into_iter().map(up), OBSTACLE.mix(0.7)))
                    .s()?;
            }
        }
        for (i, t) in s.run.tracks.iter().enumerate() {
            let c = s.colour(i, t);
            let width = if t.is_target { 3 } else { 2 };
            chart
                .draw_series(LineSeries::new(
                    thin(&t.p).into_iter().map(up),
                    c.stroke_width(width),
                ))
                .s()?
                .label(t.name.clone())
                .legend(legend_line(c));
            if let (Some(&a), Some(&b)) = (t.p.first(), t.p.last()) {
                chart.draw_series([Circle::new(up(a), 5, c.filled())]).s()?;
                chart
                    .draw_series([Cross::new(up(b), 6, c.stroke_width(2))])
                    .s()?;
            }
        }
        if let Some((v, e, shape)) = &s.polyhedron {
            let ink = BLACK.stroke_width(2);
            for &(a, b) in e {
                chart
                    .draw_series(LineSeries::new([up(v[a]), up(v[b])], ink))
                    .s()?;
            }
            chart
                .draw_series(v.iter().map(|&p| Circle::new(up(p), 4, BLACK.filled())))
                .s()?
                .label(format!("formation ({shape})"))
                .legend(legend_line(BLACK));
        }
        markers_legend!(chart, (f64, f64, f64));
        chart
            .configure_series_labels()
            .label_font((SANS, 13))
            .background_style(WHITE.mix(0.85))
            .border_style(BLACK)
            .position(SeriesLabelPosition::UpperRight)
            .draw()
            .s()
    }
}

/// The paths from above (xy) or from the side (xz).
struct Plane<'a> {
    scene: &'a Scene<'a>,
    side: bool,
}

impl Figure for Plane<'_> {
    fn stem(&self) -> &'static str {
        if self.side { "side" } else { "top" }
    }

    fn size(&self) -> (u32, u32) {
        if self.side { (1000, 600) } else { (900, 900) }
    }

    fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> DrawResult {
        let s = self.scene;
        let [xr, yr, zr] = s.ranges();
        let v = if self.side { 2 } else { 1 };
        let proj = move |p: [f64; 3]| (p[0], p[v]);
        let (title, vr, vname) = if self.side {
            ("side view (xz)", zr, "z (m)")
        } else {
            ("top view (xy)", yr, "y (m)")
        };
        let mut chart = ChartBuilder::on(root)
            .caption(
                format!("{}: {title}, obstacles {}", s.run.name, caption_time(s)),
                (SANS, 20),
            )
            .margin(15)
            .x_label_area_size(45)
            .y_label_area_size(55)
            .build_cartesian_2d(xr, vr)
            .s()?;
        chart
            .configure_mesh()
            .x_desc("x (m)")
            .y_desc(vname)
            .label_style((SANS, 13))
            .light_line_style(WHITE.mix(0.0))
            .draw()
            .s()?;
        for o in &s.run.obstacles {
            let p = o.at(s.at);
            let r = o.radius_m;
            let style = OBSTACLE.mix(0.35).filled();
            match (o.shape, self.side) {
                (Shape::Cylinder { height_m }, true) => {
                    chart
                        .draw_series([Rectangle::new(
                            [(p[0] - r, 0.0), (p[0] + r, height_m)],
                            style,
                        )])
                        .s()?;
                }
                (_, side) => {
                    let c = if side { [p[0], p[2], 0.0] } else { p };
                    let outline: Vec<(f64, f64)> =
                        ring(c, r, 0.0).iter().map(|q| (q[0], q[1])).collect();
                    chart.draw_series([Polygon::new(outline, style)]).s()?;
                }
            }
            if o.p.len() > 1 && o.p.first() != o.p.last() {
                chart
                    .draw_series(LineSeries::new(
                        thin(&o.p).into_iter().map(proj),
                        OBSTACLE.mix(0.6),
                    ))
                    .s()?;
            }
        }
        for (i, t) in s.run.tracks.iter().enumerate() {
            let c = s.colour(i, t);
            let width = if t.is_target { 3 } else { 2 };
            chart
                .draw_series(LineSeries::new(
                    thin(&t.p).into_iter().map(proj),
                    c.stroke_width(width),
                ))
                .s()?
                .label(t.name.clone())
                .legend(legend_line(c));
            if let (Some(&a), Some(&b)) = (t.p.first(), t.p.last()) {
                chart
                    .draw_series([Circle::new(proj(a), 5, c.filled())])
                    .s()?;
                chart
                    .draw_series([Cross::new(proj(b), 6, c.stroke_width(2))])
                    .s()?;
            }
        }
        if let Some((v, e, shape)) = &s.polyhedron {
            for &(a, b) in e {
                chart
                    .draw_series(LineSeries::new([proj(v[a]), proj(v[b])], BLACK))
                    .s()?;
            }
            chart
                .draw_series(v.iter().map(|&p| Circle::new(proj(p), 3, BLACK.filled())))
                .s()?
                .label(format!("formation ({shape})"))
                .legend(legend_line(BLACK));
        }
        markers_legend!(chart, (f64, f64));
        chart
            .configure_series_labels()
            .label_font((SANS, 13))
            .background_style(WHITE.mix(0.85))
            .border_style(BLACK)
            .position(SeriesLabelPosition::UpperRight)
            .draw()
            .s()
    }
}

/// A kind of event marked on the time lines.
#[derive(Debug, Clone, Copy, PartialEq)]
enum Mark {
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
fn marks(events: &[EventRecord], capture: Option<f64>) -> Vec<(f64, Mark)> {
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
fn draw_marks<DB: DrawingBackend>(
    chart: &mut ChartContext<'_, DB, Cartesian2d<RangedCoordf64, RangedCoordf64>>,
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

fn time_chart<'a, DB: DrawingBackend>(
    root: &'a DrawingArea<DB, Shift>,
    title: String,
    end: f64,
    y: std::ops::Range<f64>,
    y_desc: &str,
) -> Result<ChartContext<'a, DB, Cartesian2d<RangedCoordf64, RangedCoordf64>>, String> {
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
struct VertexDistance<'a> {
    scene: &'a Scene<'a>,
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
        chart
            .configure_series_labels()
            .label_font((SANS, 13))
            .background_style(WHITE.mix(0.85))
            .border_style(BLACK)
            .position(SeriesLabelPosition::UpperRight)
            .draw()
            .s()
    }
}

/// The downwash acceleration on each UAV, with the tolerance.
struct Downwash<'a> {
    scene: &'a Scene<'a>,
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
        chart
            .configure_series_labels()
            .label_font((SANS, 13))
            .background_style(WHITE.mix(0.85))
            .border_style(BLACK)
            .position(SeriesLabelPosition::LowerRight)
            .draw()
            .s()
    }
}

/// The CDF of each hop's latency, from latency.json's percentiles (p50, p90, p99, p99.9, max):
/// the file keeps no full histogram, so the curve joins those points.
struct Latency<'a> {
    run: &'a RunData,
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
        chart
            .configure_series_labels()
            .label_font((SANS, 13))
            .background_style(WHITE.mix(0.85))
            .border_style(BLACK)
            .position(SeriesLabelPosition::LowerRight)
            .draw()
            .s()
    }
}

/// summary.json as table rows: each scalar, and each scalar one level down as `key.sub`
/// (per-UAV maps deeper than that are left to the file).
fn summary_rows(summary: &serde_json::Value) -> Vec<(String, String)> {
    let show = |v: &serde_json::Value| -> Option<String> {
        match v {
            serde_json::Value::Null => Some("–".into()),
            serde_json::Value::Bool(b) => Some(b.to_string()),
            serde_json::Value::Number(n) => Some(match n.as_f64() {
                Some(f) if n.is_f64() => format!("{f:.3}"),
                _ => n.to_string(),
            }),
            serde_json::Value::String(s) => Some(s.clone()),
            _ => None,
        }
    };
    let mut rows = Vec::new();
    if let Some(map) = summary.as_object() {
        for (k, v) in map {
            if let Some(text) = show(v) {
                rows.push((k.clone(), text));
            } else if let Some(sub) = v.as_object() {
                for (k2, v2) in sub {
                    if let Some(text) = show(v2) {
                        rows.push((format!("{k}.{k2}"), text));
                    }
                }
            }
        }
    }
    rows
}

fn markdown(scene: &Scene<'_>, pictures: &[(String, [PathBuf; 2])], dir: &Path) -> String {
    let run = scene.run;
    let mut md = String::new();
    let _ = writeln!(md, "# Run report: {}\n", run.name);
    let _ = writeln!(
        md,
        "Drawn by `swarmhunt report` from the run folder `{}`: {} hunter(s), {:.1} s simulated.\n",
        dir.display(),
        scene.hunters,
        run.end_time_s()
    );
    // `report` writes the replay right after this page.
    let _ = writeln!(
        md,
        "[Replay in 3D]({}) — open it in a browser (offline, one file).\n",
        crate::replay::REPLAY_FILE
    );
    if run.skipped_lines > 0 {
        let _ = writeln!(
            md,
            "*{} line(s) of trajectory.csv / obstacles.csv / vertices.csv were cut off or unreadable (a killed world) and are left out.*\n",
            run.skipped_lines
        );
    }
    md.push_str("## Summary\n\n");
    match &run.summary {
        Some(s) => {
            md.push_str("| metric | value |\n|---|---|\n");
            for (k, v) in summary_rows(s) {
                let _ = writeln!(md, "| {} | {} |", cell(&k), cell(&v));
            }
        }
        None => md.push_str("No summary.json (the run did not finish writing it).\n"),
    }
    md.push('\n');
    super::picture_sections(&mut md, pictures);
    md.push_str(distance_note(run.judged.is_some()));
    if run.latency.is_some() {
        md.push_str(
            "The latency CDF joins the percentiles latency.json keeps (p50, p90, p99, p99.9, max); \
             between them it is an interpolation, not the measured distribution.\n",
        );
    } else {
        md.push_str("No latency.json in this run folder: no latency picture.\n");
    }
    md
}

/// What report.md says the distance plot measures.
fn distance_note(judged: bool) -> &'static str {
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

    #[test]
    fn summary_rows_go_one_level_down() {
        let s = serde_json::json!({"captured": true, "capture_time_s": 12.5,
            "downwash": {"exposure_s": 0.0, "max": {"hunter-0": 1.0}}, "hunters": 4});
        let rows = summary_rows(&s);
        assert!(rows.contains(&("captured".into(), "true".into())));
        assert!(rows.contains(&("capture_time_s".into(), "12.500".into())));
        assert!(rows.contains(&("downwash.exposure_s".into(), "0.000".into())));
        assert!(rows.contains(&("hunters".into(), "4".into())));
        assert!(!rows.iter().any(|(k, _)| k.starts_with("downwash.max")));
    }
}
