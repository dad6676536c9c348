//! Four `f64` lanes doing, each, exactly the IEEE operations the scalar code does: PSO*'s
//! samples, box clamp and segment lengths are worked out four samples at a time.
//!
//! Plain arrays rather than `std::arch` or a SIMD crate: every operation is written lane by
//! lane, so the compiler's vectoriser turns it into one SSE2 (two halves) or AVX2 instruction,
//! and nothing can round differently from the scalar expression it replaces (Rust never fuses
//! a multiply and an add; `sqrt`, `/` and the comparisons are exact IEEE, lane by lane). A crate
//! such as `wide` picks its instructions when the crate is compiled (SSE2 only in a default
//! build, whatever the CPU), and its `max`/`min` are the raw instructions, whose NaN rules are
//! not `f64::max`'s that the box clamp relies on; written as plain arrays, the lanes compile
//! for whatever the function around them is compiled for (AVX2 in `PsoStar::swarm_avx2`).

use std::ops::{Add, Div, Mul, Sub};

/// Lanes per vector: one AVX2 register of `f64`.
pub(crate) const LANES: usize = 4;

/// Four `f64` lanes.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct F4(pub(crate) [f64; LANES]);

impl F4 {
    #[inline(always)]
    pub(crate) fn splat(x: f64) -> Self {
        Self([x; LANES])
    }

    /// `s[at..at + 4]`.
    #[inline(always)]
    pub(crate) fn load(s: &[f64], at: usize) -> Self {
        let mut out = [0.0; LANES];
        out.copy_from_slice(&s[at..at + LANES]);
        Self(out)
    }

    /// Into `s[at..at + 4]`.
    #[inline(always)]
    pub(crate) fn store(self, s: &mut [f64], at: usize) {
        s[at..at + LANES].copy_from_slice(&self.0);
    }

    #[inline(always)]
    pub(crate) fn sqrt(self) -> Self {
        let a = self.0;
        Self([a[0].sqrt(), a[1].sqrt(), a[2].sqrt(), a[3].sqrt()])
    }

    /// `f64::max` lane by lane.
    #[inline(always)]
    pub(crate) fn max(self, o: f64) -> Self {
        let a = self.0;
        Self([a[0].max(o), a[1].max(o), a[2].max(o), a[3].max(o)])
    }

    /// The larger of each pair of lanes, by a plain comparison: for lanes that are not NaN, a
    /// value that compares as `f64::max`'s (whichever zero it picks).
    #[inline(always)]
    pub(crate) fn max_lanes(self, o: Self) -> Self {
        let (a, b) = (self.0, o.0);
        let pick = |x: f64, y: f64| if x > y { x } else { y };
        Self([
            pick(a[0], b[0]),
            pick(a[1], b[1]),
            pick(a[2], b[2]),
            pick(a[3], b[3]),
        ])
    }

    /// The smaller of each pair of lanes, as [`F4::max_lanes`].
    #[inline(always)]
    pub(crate) fn min_lanes(self, o: Self) -> Self {
        let (a, b) = (self.0, o.0);
        let pick = |x: f64, y: f64| if x < y { x } else { y };
        Self([
            pick(a[0], b[0]),
            pick(a[1], b[1]),
            pick(a[2], b[2]),
            pick(a[3], b[3]),
        ])
    }

    /// `f64::min` lane by lane.
    #[inline(always)]
    pub(crate) fn min(self, o: f64) -> Self {
        let a = self.0;
        Self([a[0].min(o), a[1].min(o), a[2].min(o), a[3].min(o)])
    }

    /// [`super::clampf`] lane by lane, without its branch: strictly inside the limits
    /// `max`/`min` give `x` back unchanged, which is what its shortcut returns, so
    /// `x.max(lo).min(hi)` is `clampf` for every `x`, NaN and signed zeros included.
    #[inline(always)]
    pub(crate) fn clamp(self, lo: f64, hi: f64) -> Self {
        self.max(lo).min(hi)
    }
}

macro_rules! lane_op {
    ($Trait:ident, $method:ident, $op:tt) => {
        impl $Trait for F4 {
            type Output = F4;
            #[inline(always)]
            fn $method(self, o: F4) -> F4 {
                let (a, b) = (self.0, o.0);
                F4([a[0] $op b[0], a[1] $op b[1], a[2] $op b[2], a[3] $op b[3]])
            }
        }
    };
}

lane_op!(Add, add, +);
lane_op!(Sub, sub, -);
lane_op!(Mul, mul, *);
lane_op!(Div, div, /);

/// Points in structure-of-arrays form: `len` points, one array per axis, each padded with
/// [`LANES`] slots past the end that a vector may read or write (their values mean nothing).
#[derive(Debug, Clone, Default)]
pub(crate) struct Points {
    pub(crate) x: Vec<f64>,
    pub(crate) y: Vec<f64>,
    pub(crate) z: Vec<f64>,
    pub(crate) len: usize,
}

impl Points {
    /// Room for `len` points (their values left as they are).
    #[inline]
    pub(crate) fn set_len(&mut self, len: usize) {
        if self.len == len && self.x.len() == len + LANES {
            return;
        }
        self.len = len;
        for a in [&mut self.x, &mut self.y, &mut self.z] {
            a.resize(len + LANES, 0.0);
        }
    }

    /// Point `j`.
    #[inline(always)]
    pub(crate) fn at(&self, j: usize) -> swarmhunt_shared::geometry::Vec3 {
        swarmhunt_shared::geometry::Vec3::new(self.x[j], self.y[j], self.z[j])
    }

    /// The points as a list, into `out` (cleared first).
    pub(crate) fn to_vec3s(&self, out: &mut Vec<swarmhunt_shared::geometry::Vec3>) {
        out.clear();
        out.extend((0..self.len).map(|j| self.at(j)));
    }
}
