//! The paths pictures: the 3D view ([`View3d`], as in the paper's Figs. 15–21) and the top
//! and side views ([`Plane`]), each with the obstacles and the formation at the capture.

use plotters::coord::Shift;
use plotters::prelude::*;

use super::{Chart2d, Scene, legend, legend_line, thin};
use crate::report::data::{ObstacleTrack, Shape};
use crate::report::draw::{DrawResult, Figure, OrText, SANS};

const OBSTACLE: RGBColor = RGBColor(120, 120, 120);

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

fn caption_time(scene: &Scene<'_>) -> String {
    match scene.capture {
        Some(t) => format!("at capture, t = {t:.1} s"),
        None => format!("not captured; at the end, t = {:.1} s", scene.at),
    }
}

/// The paths in 3D, as in the paper's Figs. 15–21.
pub(super) struct View3d<'a> {
    pub(super) scene: &'a Scene<'a>,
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
        legend(&mut chart, SeriesLabelPosition::UpperRight)
    }
}

/// The paths from above (xy) or from the side (xz).
pub(super) struct Plane<'a> {
    pub(super) scene: &'a Scene<'a>,
    pub(super) side: bool,
}

impl Figure for Plane<'_> {
    fn stem(&self) -> &'static str {
        if self.side { "side" } else { "top" }
    }

    fn size(&self) -> (u32, u32) {
        if self.side { (1000, 600) } else { (900, 900) }
    }

    fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> DrawResult {
        let mut chart = self.chart(root)?;
        for o in &self.scene.run.obstacles {
            self.draw_obstacle(&mut chart, o)?;
        }
        self.draw_tracks(&mut chart)?;
        self.draw_formation(&mut chart)?;
        markers_legend!(chart, (f64, f64));
        legend(&mut chart, SeriesLabelPosition::UpperRight)
    }
}

impl Plane<'_> {
    /// A world point as drawn: x across, and y (from above) or z (from the side) up.
    fn flat(&self, p: [f64; 3]) -> (f64, f64) {
        let v = if self.side { 2 } else { 1 };
        (p[0], p[v])
    }

    /// The axes with their caption and mesh, before anything is drawn on them.
    fn chart<'a, DB: DrawingBackend>(
        &self,
        root: &'a DrawingArea<DB, Shift>,
    ) -> Result<Chart2d<'a, DB>, String> {
        let s = self.scene;
        let [xr, yr, zr] = s.ranges();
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
        Ok(chart)
    }

    /// One obstacle where it is at the picture's time, and its path if it walked.
    fn draw_obstacle<DB: DrawingBackend>(
        &self,
        chart: &mut Chart2d<'_, DB>,
        o: &ObstacleTrack,
    ) -> DrawResult {
        let p = o.at(self.scene.at);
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
                    thin(&o.p).into_iter().map(|q| self.flat(q)),
                    OBSTACLE.mix(0.6),
                ))
                .s()?;
        }
        Ok(())
    }

    /// Each UAV's path, with a dot at its start and a cross at its end.
    fn draw_tracks<DB: DrawingBackend>(&self, chart: &mut Chart2d<'_, DB>) -> DrawResult {
        let s = self.scene;
        for (i, t) in s.run.tracks.iter().enumerate() {
            let c = s.colour(i, t);
            let width = if t.is_target { 3 } else { 2 };
            chart
                .draw_series(LineSeries::new(
                    thin(&t.p).into_iter().map(|q| self.flat(q)),
                    c.stroke_width(width),
                ))
                .s()?
                .label(t.name.clone())
                .legend(legend_line(c));
            if let (Some(&a), Some(&b)) = (t.p.first(), t.p.last()) {
                chart
                    .draw_series([Circle::new(self.flat(a), 5, c.filled())])
                    .s()?;
                chart
                    .draw_series([Cross::new(self.flat(b), 6, c.stroke_width(2))])
                    .s()?;
            }
        }
        Ok(())
    }

    /// The formation's edges and vertices around the target, if one was in force.
    fn draw_formation<DB: DrawingBackend>(&self, chart: &mut Chart2d<'_, DB>) -> DrawResult {
        let Some((v, e, shape)) = &self.scene.polyhedron else {
            return Ok(());
        };
        for &(a, b) in e {
            chart
                .draw_series(LineSeries::new([self.flat(v[a]), self.flat(v[b])], BLACK))
                .s()?;
        }
        chart
            .draw_series(
                v.iter()
                    .map(|&p| Circle::new(self.flat(p), 3, BLACK.filled())),
            )
            .s()?
            .label(format!("formation ({shape})"))
            .legend(legend_line(BLACK));
        Ok(())
    }
}
