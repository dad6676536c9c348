//! Plotting helpers: the embedded font, the colours, and one drawing written as PNG and SVG.

use std::path::{Path, PathBuf};
use std::sync::Once;

use plotters::coord::Shift;
use plotters::prelude::*;

use super::ReportError;

/// DejaVu Sans, compiled in so a picture needs no system font (licence beside the file).
const FONT: &[u8] = include_bytes!("../../assets/fonts/DejaVuSans.ttf");
/// The family every text of the report asks for.
pub const SANS: &str = "sans-serif";

/// Registers the embedded font under every style plotters may ask for; once per process.
pub fn register_font() {
    static ONCE: Once = Once::new();
    ONCE.call_once(|| {
        for style in [
            FontStyle::Normal,
            FontStyle::Bold,
            FontStyle::Italic,
            FontStyle::Oblique,
        ] {
            // The font is valid (it is compiled in): a failure here is a bug seen at once in tests.
            let _ = plotters::style::register_font(SANS, style, FONT);
        }
    });
}

/// An axis label for a count of seeds: whole numbers as integers (`5`, not `5.0`), and no label
/// between them, since half a seed means nothing.
pub fn count_label(v: &f64) -> String {
    if (v - v.round()).abs() < 1e-9 {
        format!("{}", v.round() as i64)
    } else {
        String::new()
    }
}

/// How many labels a count axis up to `top` asks plotters for: one per whole number up to ten,
/// so the ticks it picks fall on whole numbers.
pub fn count_labels(top: usize) -> usize {
    (top + 1).min(11)
}

/// A drawing error as text (plotters' errors carry the backend type).
pub type DrawResult = Result<(), String>;

/// `.s()` turns any displayable error into the text of a [`DrawResult`].
pub trait OrText<T> {
    fn s(self) -> Result<T, String>;
}

impl<T, E: std::fmt::Display> OrText<T> for Result<T, E> {
    fn s(self) -> Result<T, String> {
        self.map_err(|e| e.to_string())
    }
}

/// One picture: a file stem, a size, and how to draw it on any backend.
pub trait Figure {
    fn stem(&self) -> &'static str;
    fn size(&self) -> (u32, u32);
    fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> DrawResult;
}

/// Writes `fig` as `out/<stem>.png` and `out/<stem>.svg`; returns both paths.
pub fn render<F: Figure>(out: &Path, fig: &F) -> Result<[PathBuf; 2], ReportError> {
    register_font();
    let size = fig.size();
    let png = out.join(format!("{}.png", fig.stem()));
    {
        let root = BitMapBackend::new(&png, size).into_drawing_area();
        root.fill(&WHITE)
            .s()
            .and_then(|()| fig.draw(&root))
            .and_then(|()| root.present().s())
            .map_err(|e| ReportError::write(&png, e))?;
    }
    let svg = out.join(format!("{}.svg", fig.stem()));
    {
        let root = SVGBackend::new(&svg, size).into_drawing_area();
        root.fill(&WHITE)
            .s()
            .and_then(|()| fig.draw(&root))
            .and_then(|()| root.present().s())
            .map_err(|e| ReportError::write(&svg, e))?;
    }
    Ok([png, svg])
}

/// The target's colour, as in the paper's figures.
pub const TARGET: RGBColor = RGBColor(220, 30, 30);

/// Hunter `i` of `n`: hues spread around the wheel, keeping clear of the target's red.
pub fn hunter_colour(i: usize, n: usize) -> RGBColor {
    let h = 0.08 + 0.80 * (i as f64 + 0.5) / n.max(1) as f64;
    let l = if i.is_multiple_of(2) { 0.40 } else { 0.52 };
    hsl(h, 0.75, l)
}

/// HSL (each 0..1) to RGB.
fn hsl(h: f64, s: f64, l: f64) -> RGBColor {
    let c = (1.0 - (2.0 * l - 1.0).abs()) * s;
    let hp = h.rem_euclid(1.0) * 6.0;
    let x = c * (1.0 - (hp % 2.0 - 1.0).abs());
    let (r, g, b) = match hp as u32 {
        0 => (c, x, 0.0),
        1 => (x, c, 0.0),
        2 => (0.0, c, x),
        3 => (0.0, x, c),
        4 => (x, 0.0, c),
        _ => (c, 0.0, x),
    };
    let m = l - c / 2.0;
    let byte = |v: f64| ((v + m).clamp(0.0, 1.0) * 255.0).round() as u8;
    RGBColor(byte(r), byte(g), byte(b))
}

/// A range around `lo..hi` with `pad` of its span on each side (at least `min_span` wide).
pub fn padded(lo: f64, hi: f64, pad: f64, min_span: f64) -> std::ops::Range<f64> {
    let (lo, hi) = if lo.is_finite() && hi.is_finite() && lo <= hi {
        (lo, hi)
    } else {
        (0.0, 1.0)
    };
    let mid = (lo + hi) / 2.0;
    let half = ((hi - lo) / 2.0).max(min_span / 2.0) * (1.0 + 2.0 * pad);
    mid - half..mid + half
}

/// The least and greatest of `values`.
pub fn extent(values: impl IntoIterator<Item = f64>) -> (f64, f64) {
    values
        .into_iter()
        .filter(|v| v.is_finite())
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), v| {
            (lo.min(v), hi.max(v))
        })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn counts_are_labelled_as_whole_numbers() {
        assert_eq!(count_label(&5.0), "5");
        assert_eq!(count_label(&20.0), "20");
        assert_eq!(count_label(&0.0), "0");
        assert_eq!(count_label(&(0.1 + 0.2 + 0.7)), "1");
        assert_eq!(count_label(&2.5), "");
        assert_eq!((count_labels(3), count_labels(400)), (4, 11));
    }

    #[test]
    fn hunter_colours_differ_and_avoid_red() {
        let n = 20;
        let colours: Vec<RGBColor> = (0..n).map(|i| hunter_colour(i, n)).collect();
        for (i, a) in colours.iter().enumerate() {
            for b in &colours[i + 1..] {
                assert_ne!(a, b);
            }
            assert_ne!(*a, TARGET);
        }
    }

    #[test]
    fn padding_keeps_a_minimum_span() {
        let r = padded(1.0, 1.0, 0.0, 2.0);
        assert_eq!(r, 0.0..2.0);
        let r = padded(f64::INFINITY, f64::NEG_INFINITY, 0.0, 0.0);
        assert_eq!(r, 0.0..1.0);
    }
}
