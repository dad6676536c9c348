//! The simultaneous-encirclement gate (paper Algorithm 1): hunters that arrive early wait at the
//! edge of the range until the last one is in, then all close in together, so the target meets
//! the whole formation at once instead of one hunter at a time.

/// What the gate says this tick.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct GateDecision {
    /// Every live hunter is within range: all move to their vertices.
    pub go: bool,
    /// `hold[i]`: live hunter i stays where it is (it is within range, others are not).
    pub hold: Vec<bool>,
}

/// Algorithm 1. `distances_m[i]`: live hunter i's distance to the target. Not all within
/// `gate_range_m` (inclusive) ⇒ those within hold, the others approach (`go = false`); all
/// within ⇒ `go = true`, none hold. A NaN distance counts as out of range (that hunter keeps
/// approaching, it is never frozen by bad data). No hunters ⇒ go.
pub fn simultaneous_encirclement(distances_m: &[f64], gate_range_m: f64) -> GateDecision {
    let within: Vec<bool> = distances_m.iter().map(|d| *d <= gate_range_m).collect();
    if within.iter().all(|w| *w) {
        GateDecision {
            go: true,
            hold: vec![false; distances_m.len()],
        }
    } else {
        GateDecision {
            go: false,
            hold: within,
        }
    }
}

/// Algorithm 1 with hysteresis. Once the gate has opened it stays open while every hunter is
/// within `gate_range_m · RELEASE_FACTOR`: a hunter pushed just past the range (by avoidance, a
/// target that sprints, noise) must not freeze its teammates on every other tick. Closed, it
/// opens exactly as [`simultaneous_encirclement`] says.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct Gate {
    pub go: bool,
}

impl Gate {
    /// Stay open while everybody is within this multiple of the range.
    pub const RELEASE_FACTOR: f64 = 1.25;

    pub fn update(&mut self, distances_m: &[f64], gate_range_m: f64) -> GateDecision {
        let decision = if self.go {
            let wide = simultaneous_encirclement(distances_m, gate_range_m * Self::RELEASE_FACTOR);
            if wide.go {
                wide
            } else {
                // Reopening needs the plain range again: judge holds against it.
                simultaneous_encirclement(distances_m, gate_range_m)
            }
        } else {
            simultaneous_encirclement(distances_m, gate_range_m)
        };
        self.go = decision.go;
        decision
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn all_within_go() {
        let d = simultaneous_encirclement(&[1.0, 4.5, 3.0], 4.5);
        assert!(d.go);
        assert_eq!(d.hold, vec![false; 3]);
    }

    #[test]
    fn one_outside_the_inside_ones_hold() {
        let d = simultaneous_encirclement(&[1.0, 6.0, 3.0], 4.5);
        assert!(!d.go);
        assert_eq!(d.hold, vec![true, false, true]);
    }

    #[test]
    fn none_within_nobody_holds() {
        let d = simultaneous_encirclement(&[9.0, 6.0], 4.5);
        assert!(!d.go);
        assert_eq!(d.hold, vec![false, false]);
    }

    #[test]
    fn empty_and_nan() {
        assert_eq!(
            simultaneous_encirclement(&[], 4.5),
            GateDecision {
                go: true,
                hold: vec![]
            }
        );
        let d = simultaneous_encirclement(&[1.0, f64::NAN], 4.5);
        assert!(!d.go);
        assert_eq!(d.hold, vec![true, false]);
    }

    #[test]
    fn hysteresis_keeps_go_near_the_boundary() {
        let mut gate = Gate::default();
        // Closed: a hunter just outside keeps it closed.
        assert!(!gate.update(&[2.0, 4.6], 4.5).go);
        assert!(gate.update(&[2.0, 4.4], 4.5).go);
        // Open: flickering around 4.5 does not close it ...
        for d in [4.6, 4.4, 5.0, 4.5, 5.6] {
            let decision = gate.update(&[2.0, d], 4.5);
            assert!(decision.go, "closed at {d}");
            assert_eq!(decision.hold, vec![false, false]);
        }
        // ... leaving the wide range does, with holds judged against the plain range.
        let decision = gate.update(&[2.0, 5.7], 4.5);
        assert!(!decision.go);
        assert_eq!(decision.hold, vec![true, false]);
        assert!(!gate.go);
        // And reopening needs the plain range again.
        assert!(!gate.update(&[2.0, 5.0], 4.5).go);
        assert!(gate.update(&[2.0, 4.5], 4.5).go);
    }
}
