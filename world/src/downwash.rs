//! Downwash models (SPEC §4): the acceleration a lower drone feels from the wake of an upper one.
//!
//! Pure functions of the two drones' states; the world sums them per drone each physics step.

use swarmhunt_shared::geometry::Vec3;
use swarmhunt_shared::scenario::{DownwashModel, VehicleCfg};

/// Air density (kg/m³).
pub const RHO: f64 = 1.225;

/// Jet model constants (turbulent round jet, Bauersfeld et al. 2024).
const JET_B: f64 = 10.11;
const JET_S0: f64 = 5.817;
const JET_SPREAD_TAN: f64 = 0.105_104_235_265_676_5; // tan(6°)
const JET_PROFILE: f64 = 0.4142;
const JET_K_T: f64 = 0.27;
const JET_MIN_S: f64 = 0.05;

/// Empirical Gaussian model constants (1.53 kg calibration).
const EMP_K1: f64 = 4000.0;
const EMP_K2: f64 = 0.65;
const EMP_K3: f64 = -0.10;
const EMP_RP: f64 = 0.0775;
const EMP_MAX_R: f64 = 1.5;
const EMP_MAX_DZ: f64 = 4.0;

/// What the model needs of a drone that makes or feels downwash.
#[derive(Debug, Clone, Copy)]
pub struct Rotorcraft {
    pub position: Vec3,
    /// Unit thrust axis (body z in the world frame).
    pub thrust_axis: Vec3,
    pub thrust_n: f64,
}

/// Hover induced velocity U_H = sqrt(T / (2ρ n π R²)) of a drone giving thrust `thrust_n`.
pub fn induced_velocity(thrust_n: f64, v: &VehicleCfg) -> f64 {
    let disc = 2.0 * RHO * f64::from(v.rotors) * std::f64::consts::PI * v.rotor_radius_m.powi(2);
    (thrust_n.max(0.0) / disc).sqrt()
}

/// The jet's centreline-relative wake speed `w` (m/s) at `lower` from `upper`, or 0 outside it.
fn jet_wake_speed(upper: &Rotorcraft, lower_pos: &Vec3, v: &VehicleCfg) -> f64 {
    let rel = lower_pos - upper.position;
    let s = -rel.dot(&upper.thrust_axis); // positive below the upper drone, along its thrust axis
    if s <= JET_MIN_S {
        return 0.0;
    }
    let r = (rel + upper.thrust_axis * s).norm();
    let l = v.motor_distance_m;
    let r_half = JET_SPREAD_TAN * (s + JET_S0 * l);
    if r >= 3.0 * r_half {
        return 0.0;
    }
    let u_h = induced_velocity(upper.thrust_n, v);
    let u_c = (2.0 * u_h).min(u_h * JET_B / (s / l + JET_S0));
    let xi2 = (r / r_half).powi(2);
    u_c / (1.0 + JET_PROFILE * xi2).powi(2)
}

/// The downwash on `lower` from every drone in `uppers` (m/s², along `lower`'s thrust axis,
/// negative = pushed down). `lower` itself may be in `uppers`: a drone never pushes itself.
pub fn downwash_accel(
    model: DownwashModel,
    lower: &Rotorcraft,
    uppers: &[Rotorcraft],
    v: &VehicleCfg,
) -> f64 {
    match model {
        DownwashModel::Off => 0.0,
        DownwashModel::Jet => {
            let u_h_lower = induced_velocity(lower.thrust_n, v);
            if u_h_lower <= 0.0 {
                // A drone without thrust loses no lift; the wake still hits it, which the jet
                // model does not describe. Treat it as unaffected.
                return 0.0;
            }
            // Superposition of w² (the loss is quadratic in w), then capped: several wakes do
            // not add linearly (arXiv 2312.03488), and the loss can never exceed the thrust.
            let w2: f64 = uppers
                .iter()
                .filter(|u| {
                    !std::ptr::eq(*u, lower) && (u.position - lower.position).norm_squared() > 1e-12
                })
                .map(|u| jet_wake_speed(u, &lower.position, v).powi(2))
                .sum();
            let loss = (JET_K_T * lower.thrust_n * w2 / u_h_lower.powi(2)).min(lower.thrust_n);
            -loss / v.mass_kg
        }
        DownwashModel::Empirical => {
            let total: f64 = uppers
                .iter()
                .filter(|u| (u.position - lower.position).norm_squared() > 1e-12)
                .map(|u| {
                    let dz = u.position.z - lower.position.z;
                    let r = (u.position.xy() - lower.position.xy()).norm();
                    if dz <= 0.0 || dz >= EMP_MAX_DZ || r >= EMP_MAX_R {
                        return 0.0;
                    }
                    // σ goes to zero (and negative) close below the upper drone: clamp it.
                    let sigma = (EMP_K2 * dz + EMP_K3).max(0.05);
                    EMP_K1 * (EMP_RP / (4.0 * dz)).powi(2) * (-0.5 * (r / sigma).powi(2)).exp()
                })
                .sum();
            // The model gives a force (N); capped like the jet model at the drone's own thrust.
            -total.min(lower.thrust_n) / v.mass_kg
        }
    }
}

/// The downwash on every drone of `drones` from all the others: `out[i]` is
/// `downwash_accel(model, &drones[i], drones, v)`, bit for bit. Each drone's induced velocity is
/// worked out once, and a pair is skipped as soon as the wake is known to be exactly 0: by
/// [`JetReach`] before any vector work, or by the model's own cut-offs (below the jet's start,
/// outside its 3·r½ cone, out of the empirical model's reach). A skipped pair still adds the
/// +0.0 the reference sum adds for it, so the sums round the same, sign of zero included.
pub fn downwash_all(
    model: DownwashModel,
    drones: &[Rotorcraft],
    v: &VehicleCfg,
    out: &mut Vec<f64>,
) {
    downwash_all_with(model, drones, v, out, &mut DownwashScratch::default());
}

/// What [`downwash_all_with`] keeps from one call to the next: the drones' order by height,
/// which a physics step later they are nearly in still.
#[derive(Debug, Clone, Default)]
pub struct DownwashScratch {
    /// Drone indices, lowest first.
    order: Vec<u32>,
    /// The drones in that order, each with the reach of its own wake.
    by_height: Vec<Upper>,
    /// Induced velocity of each drone.
    u_h: Vec<f64>,
    /// Bit j: drone j's wake may reach the drone at hand.
    near: Vec<u64>,
}

/// A drone as a maker of wake: where it is, and [`JetReach`]'s bounds for its own tilt alone
/// (σ = |a_xy|, γ = a_z of its axis), tightened by h ≤ s·σ + r (the horizontal offset from
/// its axis point plus the distance to the axis): h < (σ + k)s + kc, and
/// s·(1 − σ(σ + k)) < σkc + dz·a_z. With σ ≤ σ_max ≤ 1 this spare is at least [`JetReach`]'s.
#[derive(Debug, Clone, Copy)]
struct Upper {
    position: Vec3,
    index: u32,
    /// A drone at least this far below it (dz = its z − the other's, m) feels nothing.
    dz_floor: f64,
    /// S = (`s_offset` + max(dz, 0))·`s_scale`; h < `spread`·S + kc.
    s_offset: f64,
    s_scale: f64,
    spread: f64,
}

impl Upper {
    fn new(d: &Rotorcraft, index: u32, kc: f64) -> Self {
        let k = 3.0 * JET_SPREAD_TAN;
        let sigma = d.thrust_axis.xy().norm();
        let spare = 1.0 - sigma * (sigma + k);
        let dz_min = (JET_MIN_S * spare - sigma * kc) / d.thrust_axis.z;
        Upper {
            position: d.position,
            index,
            dz_floor: dz_min.min(0.0) - 2e-6,
            s_offset: sigma * kc,
            s_scale: 1.0 / spare,
            spread: sigma + k,
        }
    }

    /// The squared horizontal distance from it at and beyond which a drone `dz` below it feels
    /// nothing (widened by far more than rounding, as [`JetReach`]'s).
    #[inline]
    fn horizontal_reach2(&self, dz: f64, kc: f64) -> f64 {
        let s = (self.s_offset + dz.max(0.0)) * self.s_scale;
        let h = (self.spread * s + kc) * (1.0 + 1e-9) + 1e-6;
        h * h
    }
}

impl DownwashScratch {
    /// Sorts the drones by height (insertion sort from the last order: they move little).
    fn sort(&mut self, drones: &[Rotorcraft], kc: f64) {
        let n = drones.len();
        if self.order.len() != n {
            self.order = (0..n as u32).collect();
        }
        let z = |k: u32| drones[k as usize].position.z;
        for k in 1..n {
            let mut m = k;
            while m > 0 && z(self.order[m - 1]).total_cmp(&z(self.order[m])).is_gt() {
                self.order.swap(m - 1, m);
                m -= 1;
            }
        }
        self.by_height.clear();
        let placed = self
            .order
            .iter()
            .map(|&k| Upper::new(&drones[k as usize], k, kc));
        self.by_height.extend(placed);
    }
}

/// [`downwash_all`] with its working memory kept in `scratch`. Where [`JetReach`] bounds the
/// jet, each drone looks only at the drones higher than the lowest [`Upper`] floor (a range of
/// the drones sorted by height) and sums the wakes of those within their own reach in index
/// order, as the reference does: the terms it leaves out are all +0.0, and adding +0.0 changes
/// a sum of terms ≥ +0 only if it is the first term, which is added when the reference has one.
pub fn downwash_all_with(
    model: DownwashModel,
    drones: &[Rotorcraft],
    v: &VehicleCfg,
    out: &mut Vec<f64>,
    scratch: &mut DownwashScratch,
) {
    out.clear();
    match model {
        DownwashModel::Off => out.resize(drones.len(), 0.0),
        DownwashModel::Jet => {
            scratch.u_h.clear();
            let u_h = drones.iter().map(|d| induced_velocity(d.thrust_n, v));
            scratch.u_h.extend(u_h);
            let reach = JetReach::new(drones, v);
            if reach.culls() {
                scratch.sort(drones, reach.kc);
                let floor = scratch
                    .by_height
                    .iter()
                    .map(|u| u.dz_floor)
                    .fold(0.0, f64::min);
                let (u_h, by_height, near) = (&scratch.u_h, &scratch.by_height, &mut scratch.near);
                out.extend(
                    (0..drones.len())
                        .map(|i| jet_near(i, drones, u_h, by_height, floor, near, reach.kc, v)),
                );
            } else {
                let u_h = &scratch.u_h;
                out.extend((0..drones.len()).map(|i| jet_on(i, drones, u_h, &reach, v)));
            }
        }
        DownwashModel::Empirical => {
            out.extend(drones.iter().map(|d| downwash_accel(model, d, drones, v)));
        }
    }
}

/// Where a jet can reach, from the tilts of all the drones this physics step.
///
/// The wake of an upper drone U (unit thrust axis a, tilted by θ: |a_xy| = sin θ ≤ σ,
/// a_z = cos θ ≥ γ) on a lower one L is nonzero only if s = −(L − U)·a > `JET_MIN_S` and the
/// distance r from L to the axis is < k(s + c), with k = 3·tan 6° and c = `JET_S0`·l. Then, with
/// h the horizontal distance and dz = U.z − L.z:
/// - h ≤ |L − U| = √(s² + r²) < (1 + k)s + kc, and s ≤ hσ + dz·a_z, so
///   s·(1 − σ(1 + k)) < σkc + dz·a_z;
/// - for dz ≤ 0 (dz·a_z ≤ dz·γ) and s > `JET_MIN_S` that needs
///   dz > (`JET_MIN_S`·(1 − σ(1 + k)) − σkc)/γ: below that the wake is exactly 0;
/// - otherwise (dz·a_z ≤ max(dz, 0)) s < S = (σkc + max(dz, 0))/(1 − σ(1 + k)), so the wake is
///   exactly 0 where h ≥ (1 + k)S + kc.
///
/// Both bounds are widened by far more than rounding (1e-6 m, 1e-9 relative). When the tilts
/// are too steep for them (σ(1 + k) ≥ 0.9, γ ≤ 0.1), an axis is not unit length, or anything is
/// not finite, nothing is skipped.
#[derive(Debug, Clone, Copy)]
struct JetReach {
    /// Pairs with dz at or below this (m, < −1e-6) feel nothing.
    dz_floor: f64,
    /// S = (`s_offset` + max(dz, 0))·`s_scale`.
    s_offset: f64,
    s_scale: f64,
    /// k·c (m).
    kc: f64,
}

impl JetReach {
    const NONE: JetReach = JetReach {
        dz_floor: f64::NEG_INFINITY,
        s_offset: f64::INFINITY,
        s_scale: 1.0,
        kc: f64::INFINITY,
    };

    /// Does it bound anything (not [`Self::NONE`])? Then every position and axis is finite.
    fn culls(&self) -> bool {
        self.dz_floor.is_finite()
    }

    fn new(drones: &[Rotorcraft], v: &VehicleCfg) -> Self {
        let (mut sigma, mut gamma) = (0.0f64, 1.0f64);
        for d in drones {
            let a = d.thrust_axis;
            let finite = a.iter().chain(d.position.iter()).all(|c| c.is_finite());
            if !finite || (a.norm() - 1.0).abs() > 1e-12 {
                return Self::NONE;
            }
            sigma = sigma.max(a.xy().norm());
            gamma = gamma.min(a.z);
        }
        let k = 3.0 * JET_SPREAD_TAN;
        let kc = k * JET_S0 * v.motor_distance_m;
        let spare = 1.0 - sigma * (1.0 + k);
        if !(spare >= 0.1 && gamma > 0.1 && kc.is_finite() && kc >= 0.0) {
            return Self::NONE;
        }
        let dz_min = (JET_MIN_S * spare - sigma * kc) / gamma;
        JetReach {
            dz_floor: dz_min.min(0.0) - 2e-6,
            s_offset: sigma * kc,
            s_scale: 1.0 / spare,
            kc,
        }
    }

    /// Can the upper drone's wake be nonzero at a lower one `dz` below it and `h2` apart
    /// horizontally (squared)?
    #[inline]
    fn horizontal_reach2(&self, dz: f64) -> f64 {
        let k = 3.0 * JET_SPREAD_TAN;
        let s = (self.s_offset + dz.max(0.0)) * self.s_scale;
        let h = ((1.0 + k) * s + self.kc) * (1.0 + 1e-9) + 1e-6;
        h * h
    }
}

/// The reference's test of which drones count: more than 1e-6 m apart (false for NaN).
fn apart(distance2: f64) -> bool {
    distance2 > 1e-12
}

/// [`downwash_accel`]'s jet branch for `drones[i]`, with `u_h[j]` the induced velocity of `j`.
fn jet_on(i: usize, drones: &[Rotorcraft], u_h: &[f64], reach: &JetReach, v: &VehicleCfg) -> f64 {
    let lower = &drones[i];
    let u_h_lower = u_h[i];
    if u_h_lower <= 0.0 {
        return 0.0;
    }
    // The reference's empty sum, whatever the sign of zero the standard library starts from.
    let mut w2: f64 = std::iter::empty::<f64>().sum();
    for (j, upper) in drones.iter().enumerate() {
        if j == i {
            continue;
        }
        let dz = upper.position.z - lower.position.z;
        if dz <= reach.dz_floor {
            // Out of reach, and more than 1e-6 m apart: a term of the reference's sum, 0.
            w2 += 0.0;
            continue;
        }
        if !apart((upper.position - lower.position).norm_squared()) {
            continue; // not in the reference's sum
        }
        let h2 = (upper.position.xy() - lower.position.xy()).norm_squared();
        if h2 >= reach.horizontal_reach2(dz) {
            w2 += 0.0;
            continue;
        }
        w2 += jet_term(lower, upper, u_h[j], v.motor_distance_m);
    }
    let loss = (JET_K_T * lower.thrust_n * w2 / u_h_lower.powi(2)).min(lower.thrust_n);
    -loss / v.mass_kg
}

/// `jet_wake_speed(upper, lower)²` step by step, with `u_h_upper` the upper drone's induced
/// velocity and `l` the motor distance: 0.0 where it leaves with 0.
#[inline]
fn jet_term(lower: &Rotorcraft, upper: &Rotorcraft, u_h_upper: f64, l: f64) -> f64 {
    let rel = lower.position - upper.position;
    let s = -rel.dot(&upper.thrust_axis);
    if s <= JET_MIN_S {
        return 0.0;
    }
    let r = (rel + upper.thrust_axis * s).norm();
    let r_half = JET_SPREAD_TAN * (s + JET_S0 * l);
    if r >= 3.0 * r_half {
        return 0.0;
    }
    let u_c = (2.0 * u_h_upper).min(u_h_upper * JET_B / (s / l + JET_S0));
    let xi2 = (r / r_half).powi(2);
    (u_c / (1.0 + JET_PROFILE * xi2).powi(2)).powi(2)
}

/// [`jet_on`] for a [`JetReach`] that [culls](JetReach::culls), looking only at the drones
/// above `floor` (the lowest [`Upper::dz_floor`]) in `by_height` (the drones sorted by height),
/// each within its own reach, and summing in index order.
#[allow(clippy::too_many_arguments)]
fn jet_near(
    i: usize,
    drones: &[Rotorcraft],
    u_h: &[f64],
    by_height: &[Upper],
    floor: f64,
    near: &mut Vec<u64>,
    kc: f64,
    v: &VehicleCfg,
) -> f64 {
    let lower = &drones[i];
    let u_h_lower = u_h[i];
    if u_h_lower <= 0.0 {
        return 0.0;
    }
    let p = lower.position;
    // Below this no drone passes the exact test `dz > dz_floor` (widened far past rounding).
    let lowest = p.z + floor - (1e-6 + 1e-9 * p.z.abs());
    let from = by_height.partition_point(|u| u.position.z < lowest);
    near.clear();
    near.resize(drones.len().div_ceil(64), 0);
    // Drones other than `lower` within 1e-6 m of it: not in the reference's sum.
    let mut close = 0usize;
    for u in &by_height[from..] {
        let j = u.index as usize;
        if j == i {
            continue;
        }
        let q = u.position;
        let dz = q.z - p.z;
        if dz <= u.dz_floor {
            continue;
        }
        // Out of reach sideways first, the common case. Such a drone more than 1e-6 m away
        // horizontally is more than that in full too (the full squared distance rounds to no
        // less than the horizontal one), so the reference neither sums it nor counts it close.
        let h2 = (q.xy() - p.xy()).norm_squared();
        let reach2 = u.horizontal_reach2(dz, kc);
        if h2 >= reach2 && apart(h2) {
            continue;
        }
        if !apart((q - p).norm_squared()) {
            close += 1;
        } else if h2 < reach2 {
            near[j / 64] |= 1 << (j % 64);
        }
    }
    // The reference's empty sum, then its first +0.0 if it has any term at all.
    let mut w2: f64 = std::iter::empty::<f64>().sum();
    if drones.len() - 1 > close {
        w2 += 0.0;
    }
    for (w, &bits) in near.iter().enumerate() {
        let mut bits = bits;
        while bits != 0 {
            let j = w * 64 + bits.trailing_zeros() as usize;
            bits &= bits - 1;
            w2 += jet_term(lower, &drones[j], u_h[j], v.motor_distance_m);
        }
    }
    let loss = (JET_K_T * lower.thrust_n * w2 / u_h_lower.powi(2)).min(lower.thrust_n);
    -loss / v.mass_kg
}

#[cfg(test)]
mod tests {
    use super::*;
    use swarmhunt_shared::GRAVITY;
    use swarmhunt_shared::scenario::AvoidanceCfg;

    fn hover(at: Vec3) -> Rotorcraft {
        let v = VehicleCfg::default();
        Rotorcraft {
            position: at,
            thrust_axis: Vec3::z(),
            thrust_n: v.mass_kg * GRAVITY,
        }
    }

    fn below(model: DownwashModel, dz: f64, dr: f64) -> f64 {
        let v = VehicleCfg::default();
        let upper = hover(Vec3::new(0.0, 0.0, 10.0));
        let lower = hover(Vec3::new(dr, 0.0, 10.0 - dz));
        -downwash_accel(model, &lower, &[upper], &v)
    }

    fn within(value: f64, expected: f64, rel: f64) -> bool {
        (value - expected).abs() <= rel * expected
    }

    #[test]
    fn jet_on_axis_matches_spec_reference_values() {
        for (dz, expected) in [(0.5, 5.0), (1.0, 3.4), (2.0, 1.9), (4.0, 0.8)] {
            let a = below(DownwashModel::Jet, dz, 0.0);
            assert!(
                within(a, expected, 0.10),
                "jet at {dz} m: {a} vs {expected}"
            );
        }
    }

    #[test]
    fn empirical_on_axis_matches_spec_reference_values() {
        for (dz, expected) in [(0.5, 3.9), (1.0, 0.98), (2.0, 0.24)] {
            let a = below(DownwashModel::Empirical, dz, 0.0);
            assert!(
                within(a, expected, 0.10),
                "empirical at {dz} m: {a} vs {expected}"
            );
        }
    }

    #[test]
    fn nothing_above_and_nothing_when_off() {
        for model in [
            DownwashModel::Jet,
            DownwashModel::Empirical,
            DownwashModel::Off,
        ] {
            for dz in [-0.3, -1.0, -3.0] {
                assert_eq!(below(model, dz, 0.0), 0.0, "{model:?} above at {dz}");
            }
        }
        assert_eq!(below(DownwashModel::Off, 1.0, 0.0), 0.0);
    }

    #[test]
    fn falls_monotonically_with_lateral_offset() {
        for model in [DownwashModel::Jet, DownwashModel::Empirical] {
            for dz in [0.5, 1.0, 2.0, 3.0] {
                let mut last = f64::INFINITY;
                for k in 0..60 {
                    let a = below(model, dz, k as f64 * 0.025);
                    assert!(
                        a <= last + 1e-12,
                        "{model:?} dz={dz} rises at r={}",
                        k as f64 * 0.025
                    );
                    last = a;
                }
                assert!(last < below(model, dz, 0.0));
            }
        }
    }

    #[test]
    fn tilted_upper_drone_tilts_its_wake() {
        let v = VehicleCfg::default();
        let tilt = 0.3_f64;
        let upper = Rotorcraft {
            position: Vec3::new(0.0, 0.0, 10.0),
            thrust_axis: Vec3::new(tilt.sin(), 0.0, tilt.cos()),
            thrust_n: v.mass_kg * GRAVITY,
        };
        let straight = hover(Vec3::new(0.0, 0.0, 8.0));
        let along_wake = hover(Vec3::new(-2.0 * tilt.tan(), 0.0, 8.0));
        let a_straight = -downwash_accel(DownwashModel::Jet, &straight, &[upper], &v);
        let a_wake = -downwash_accel(DownwashModel::Jet, &along_wake, &[upper], &v);
        assert!(a_wake > a_straight);
    }

    #[test]
    fn several_wakes_are_capped() {
        let v = VehicleCfg::default();
        let uppers: Vec<Rotorcraft> = (0..10)
            .map(|k| hover(Vec3::new(0.0, 0.0, 10.06 + 0.01 * k as f64)))
            .collect();
        let lower = hover(Vec3::new(0.0, 0.0, 10.0));
        let a = -downwash_accel(DownwashModel::Jet, &lower, &uppers, &v);
        assert!(a <= GRAVITY + 1e-9, "{a}");
    }

    fn close(a: f64, b: f64) -> bool {
        (a - b).abs() < 1e-9
    }

    /// The acceleration on a hovering drone at `upper + offset` from a hovering `upper`.
    fn at(model: DownwashModel, upper: Rotorcraft, offset: Vec3) -> f64 {
        let lower = hover(upper.position + offset);
        downwash_accel(model, &lower, &[upper], &VehicleCfg::default())
    }

    #[test]
    fn hover_induced_velocity_by_hand() {
        // U_H = √(T / (2ρ n π R²)): 2·1.225·4·π·0.127² ≈ 0.496573 m², T = 1.5·9.81 N.
        let v = VehicleCfg::default();
        let disc = 2.0 * 1.225 * 4.0 * std::f64::consts::PI * 0.127 * 0.127;
        assert!(close(disc, 0.496_573_329_515_547_9));
        let t = 1.5 * GRAVITY;
        assert!(close(induced_velocity(t, &v), (t / disc).sqrt()));
        assert!(close(induced_velocity(t, &v), 5.443_627_985_071_227_5));
        assert_eq!(induced_velocity(-1.0, &v), 0.0);
        assert_eq!(induced_velocity(0.0, &v), 0.0);
    }

    /// Jet model by hand, hovering pair, l = 0.32 m: r½ = tan 6°·(s + 5.817 l),
    /// u_c = min(2U_H, U_H·10.11/(s/l + 5.817)), w = u_c/(1 + 0.4142 (r/r½)²)², and the loss
    /// K_T·T·w²/U_H² over the mass.
    #[test]
    fn jet_model_by_hand() {
        let upper = hover(Vec3::new(1.0, 2.0, 10.0));
        let jet = DownwashModel::Jet;
        // On the axis 1 m below.
        assert!(close(
            at(jet, upper, Vec3::new(0.0, 0.0, -1.0)),
            -3.385_834_700_611_175_8
        ));
        // 0.2 m aside of it: r/r½ = 0.2/0.300749.
        assert!(close(
            at(jet, upper, Vec3::new(0.2, 0.0, -1.0)),
            -1.727_720_263_036_542_2
        ));
        assert!(close(
            at(jet, upper, Vec3::new(0.0, -0.2, -1.0)),
            -1.727_720_263_036_542_2
        ));
        // Close under it, 0.1 m: u_c = U_H·10.11/(0.3125 + 5.817) ≈ 1.65 U_H.
        assert!(close(
            at(jet, upper, Vec3::new(0.0, 0.0, -0.1)),
            -7.205_846_126_351_375
        ));
        // Beyond 3 r½ (0.902 m at s = 1): nothing; within the 5 cm under the rotors: nothing.
        assert_eq!(at(jet, upper, Vec3::new(1.0, 0.0, -1.0)), 0.0);
        assert_eq!(at(jet, upper, Vec3::new(0.0, 0.0, -0.04)), 0.0);
        // A tilted upper drone: s = 1.5 along its axis, 0.1 m off it.
        let tilt = 0.3_f64;
        let axis = Vec3::new(tilt.sin(), 0.0, tilt.cos());
        let across = Vec3::new(tilt.cos(), 0.0, -tilt.sin());
        let tilted = Rotorcraft {
            thrust_axis: axis,
            ..upper
        };
        assert!(close(
            at(jet, tilted, -axis * 1.5 + across * 0.1),
            -2.153_152_958_808_529
        ));
    }

    /// Empirical model by hand: 4000·(0.0775/(4 dz))²·exp(−½ (r/σ)²) N with
    /// σ = max(0.65 dz − 0.10, 0.05), over the mass.
    #[test]
    fn empirical_model_by_hand() {
        let upper = hover(Vec3::new(-1.0, 3.0, 8.0));
        let emp = DownwashModel::Empirical;
        // dz = 1, r = 0.3: σ = 0.55.
        let want =
            -4000.0 * (0.0775f64 / 4.0).powi(2) * (-0.5 * (0.3f64 / 0.55).powi(2)).exp() / 1.5;
        assert!(close(want, -0.862_673_314_366_549_4));
        assert!(close(at(emp, upper, Vec3::new(0.0, 0.3, -1.0)), want));
        // dz = 0.2, r = 0.1: σ clamped to 0.05 (0.65·0.2 − 0.1 = 0.03).
        assert!(close(
            at(emp, upper, Vec3::new(0.1, 0.0, -0.2)),
            -3.386_906_437_249_604
        ));
        // Out of range axially (≥ 4 m) or radially (≥ 1.5 m), or above: nothing.
        for offset in [
            Vec3::new(0.0, 0.0, -4.5),
            Vec3::new(0.0, 0.0, -4.0),
            Vec3::new(1.6, 0.0, -1.0),
            Vec3::new(0.0, 1.5, -1.0),
            Vec3::new(0.3, 0.0, 0.0),
        ] {
            assert_eq!(at(emp, upper, offset), 0.0, "{offset:?}");
        }
        // Capped at the drone's own thrust: at most g.
        assert!(close(at(emp, upper, Vec3::new(0.0, 0.0, -0.1)), -GRAVITY));
    }

    #[test]
    fn wakes_add_and_a_drone_never_pushes_itself() {
        let v = VehicleCfg::default();
        let lower = hover(Vec3::new(0.0, 0.0, 5.0));
        let a = hover(Vec3::new(0.0, 0.0, 6.0));
        let b = hover(Vec3::new(0.2, 0.0, 6.0));
        for model in [DownwashModel::Jet, DownwashModel::Empirical] {
            let one = downwash_accel(model, &lower, &[a], &v);
            let with_self = downwash_accel(model, &lower, &[a, lower], &v);
            assert_eq!(one, with_self, "{model:?}");
            let two = downwash_accel(model, &lower, &[a, b], &v);
            let b_only = downwash_accel(model, &lower, &[b], &v);
            // Empirical forces add; jet w² adds and the loss is linear in w², so both add.
            assert!(close(two, one + b_only), "{model:?}");
            assert!(two < one && one < 0.0);
        }
    }

    #[test]
    fn translation_invariant() {
        // The same pair anywhere, also placed symmetrically about the origin.
        for model in [DownwashModel::Jet, DownwashModel::Empirical] {
            let reference = at(
                model,
                hover(Vec3::new(3.0, -2.0, 7.0)),
                Vec3::new(0.1, 0.1, -1.0),
            );
            assert!(reference < 0.0);
            for upper in [Vec3::new(-0.05, -0.05, 0.5), Vec3::new(10.0, 10.0, 20.0)] {
                let got = at(model, hover(upper), Vec3::new(0.1, 0.1, -1.0));
                assert!(
                    close(got, reference),
                    "{model:?} at {upper:?}: {got} vs {reference}"
                );
            }
        }
    }

    /// The avoidance cylinder and the downwash share one geometry: a hovering neighbour anywhere
    /// outside the default cylinder leaves the default tolerance unbroken (SPEC §4).
    #[test]
    fn default_avoidance_cylinder_holds_the_tolerance() {
        let cyl = AvoidanceCfg::default();
        let tolerance = swarmhunt_shared::scenario::DownwashCfg::default().tolerance_mps2;
        let mut worst: f64 = 0.0;
        for model in [DownwashModel::Jet, DownwashModel::Empirical] {
            for iz in 0..=120 {
                let dz = iz as f64 * 0.05; // 0 .. 6 m below
                for ir in 0..=80 {
                    let dr = ir as f64 * 0.025; // 0 .. 2 m aside
                    let outside = dr >= cyl.r_sens_m || dz >= cyl.h_sens_m;
                    if outside {
                        worst = worst.max(below(model, dz, dr));
                    }
                }
            }
        }
        assert!(
            worst < tolerance,
            "worst downwash outside the cylinder: {worst} m/s²"
        );
        // And the cylinder is not needlessly large: just inside its axial edge the wake bites.
        assert!(below(DownwashModel::Jet, cyl.h_sens_m - 0.2, 0.0) > 0.9 * tolerance);
    }

    #[test]
    fn all_at_once_is_bit_identical_to_one_at_a_time() {
        use rand::{RngExt, SeedableRng};
        let v = VehicleCfg::default();
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(32);
        let mut felt = 0;
        // Kept across rounds, as the world keeps it: last round's order, of other drones.
        let mut kept = DownwashScratch::default();
        for round in 0..300 {
            let n = 1 + round % 40;
            // Stacked columns, so that many pairs are in each other's wakes; some coincide.
            let drones: Vec<Rotorcraft> = (0..n)
                .map(|_| {
                    let column = f64::from(rng.random_range(0..4u8));
                    let position = if rng.random::<f64>() < 0.05 {
                        Vec3::new(column, 0.0, 5.0)
                    } else {
                        Vec3::new(
                            column + rng.random_range(-0.6..0.6),
                            rng.random_range(-0.6..0.6),
                            rng.random_range(0.0..10.0),
                        )
                    };
                    let lean = [0.0, 0.2, 0.5][round % 3];
                    let tilt = Vec3::new(
                        lean * rng.random_range(-1.0..1.0),
                        lean * rng.random_range(-1.0..1.0),
                        1.0,
                    );
                    let thrust_n = match rng.random_range(0..10u8) {
                        0 => 0.0,
                        _ => rng.random_range(5.0..40.0),
                    };
                    Rotorcraft {
                        position,
                        thrust_axis: tilt.normalize(),
                        thrust_n,
                    }
                })
                .collect();
            for model in [
                DownwashModel::Jet,
                DownwashModel::Empirical,
                DownwashModel::Off,
            ] {
                let mut all = Vec::new();
                downwash_all(model, &drones, &v, &mut all);
                let one: Vec<u64> = drones
                    .iter()
                    .map(|d| downwash_accel(model, d, &drones, &v).to_bits())
                    .collect();
                let all: Vec<u64> = all.iter().map(|a| a.to_bits()).collect();
                assert_eq!(all, one, "round {round}, {model:?}");
                let mut again = Vec::new();
                downwash_all_with(model, &drones, &v, &mut again, &mut kept);
                let again: Vec<u64> = again.iter().map(|a| a.to_bits()).collect();
                assert_eq!(again, one, "round {round}, {model:?}, kept scratch");
                felt += all.iter().filter(|a| f64::from_bits(**a) != 0.0).count();
            }
        }
        assert!(felt > 1000, "too few drones in a wake to test: {felt}");
    }
}
