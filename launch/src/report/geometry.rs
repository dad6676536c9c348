//! The formation read back from events.jsonl: an `assignment` event gives, for each hunter in
//! `live`, its offset from the target (`offsets[j]` belongs to `live[j]`), in force until the next.

use swarmhunt_shared::runfolder::{EventRecord, RunEvent};

use super::data::Track;

/// One `assignment` event.
#[derive(Debug, Clone, PartialEq)]
pub struct Formation {
    pub t: f64,
    pub shape: String,
    /// (hunter, offset from the target).
    pub slots: Vec<(String, [f64; 3])>,
}

/// Every assignment in time order.
pub fn formations(events: &[EventRecord]) -> Vec<Formation> {
    let mut out: Vec<Formation> = events
        .iter()
        .filter_map(|e| match &e.event {
            RunEvent::Assignment {
                live,
                shape,
                offsets,
                ..
            } => Some(Formation {
                t: e.t,
                shape: shape.clone(),
                slots: live
                    .iter()
                    .zip(offsets)
                    .filter(|(_, o)| o.len() == 3)
                    .map(|(h, o)| (h.clone(), [o[0], o[1], o[2]]))
                    .collect(),
            }),
            _ => None,
        })
        .collect();
    out.sort_by(|a, b| a.t.total_cmp(&b.t));
    out
}

/// The formation in force at `t`: the last assigned at or before it.
pub fn in_force(formations: &[Formation], t: f64) -> Option<&Formation> {
    let i = formations.partition_point(|f| f.t <= t + 1e-9);
    i.checked_sub(1).map(|i| &formations[i])
}

pub fn add(a: [f64; 3], b: [f64; 3]) -> [f64; 3] {
    [a[0] + b[0], a[1] + b[1], a[2] + b[2]]
}

pub fn dist(a: [f64; 3], b: [f64; 3]) -> f64 {
    ((a[0] - b[0]).powi(2) + (a[1] - b[1]).powi(2) + (a[2] - b[2]).powi(2)).sqrt()
}

/// The vertices of `f` around a target at `target`, in slot order.
pub fn vertices(f: &Formation, target: [f64; 3]) -> Vec<[f64; 3]> {
    f.slots.iter().map(|(_, o)| add(target, *o)).collect()
}

/// The wireframe of a polyhedron from its vertices: on a platonic solid the edges are exactly the
/// shortest vertex pairs, so a pair is joined when it is within 15 % of the nearer neighbour
/// distance of both ends (a loose hull-like mesh for the `spread` shapes). Up to three vertices
/// are all joined.
pub fn edges(vertices: &[[f64; 3]]) -> Vec<(usize, usize)> {
    let n = vertices.len();
    let pairs = (0..n).flat_map(|i| (i + 1..n).map(move |j| (i, j)));
    if n <= 3 {
        return pairs.collect();
    }
    let nearest: Vec<f64> = (0..n)
        .map(|i| {
            (0..n)
                .filter(|&j| j != i)
                .map(|j| dist(vertices[i], vertices[j]))
                .fold(f64::INFINITY, f64::min)
        })
        .collect();
    pairs
        .filter(|&(i, j)| dist(vertices[i], vertices[j]) <= 1.15 * nearest[i].max(nearest[j]))
        .collect()
}

/// Hunter `hunter`'s distance to its vertex on each of its rows that has a formation in force
/// and a target row on the same tick: (t, m).
pub fn vertex_distance(
    hunter: &Track,
    target: &Track,
    formations: &[Formation],
) -> Vec<(f64, f64)> {
    let target_at: std::collections::HashMap<u64, [f64; 3]> = target
        .tick
        .iter()
        .copied()
        .zip(target.p.iter().copied())
        .collect();
    hunter
        .t
        .iter()
        .zip(&hunter.tick)
        .zip(&hunter.p)
        .filter_map(|((&t, tick), &p)| {
            let f = in_force(formations, t)?;
            let (_, offset) = f.slots.iter().find(|(h, _)| *h == hunter.name)?;
            let tp = target_at.get(tick)?;
            Some((t, dist(p, add(*tp, *offset))))
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    fn assignment(t: f64, live: &[&str], offsets: &[[f64; 3]]) -> EventRecord {
        EventRecord {
            t,
            wall_s: 0.0,
            event: RunEvent::Assignment {
                epoch: 1,
                live: live.iter().map(|s| s.to_string()).collect(),
                shape: "pair".into(),
                radius_m: 1.0,
                offsets: offsets.iter().map(|o| o.to_vec()).collect(),
            },
        }
    }

    #[test]
    fn offsets_belong_to_the_live_hunters_in_order() {
        let events = [
            assignment(
                0.0,
                &["hunter-0", "hunter-1"],
                &[[1.0, 0.0, 0.0], [-1.0, 0.0, 0.0]],
            ),
            assignment(5.0, &["hunter-1"], &[[0.0, 2.0, 0.0]]),
        ];
        let f = formations(&events);
        assert_eq!(in_force(&f, 4.9).expect("first").slots.len(), 2);
        let later = in_force(&f, 5.0).expect("second");
        assert_eq!(later.slots, vec![("hunter-1".to_string(), [0.0, 2.0, 0.0])]);
        assert_eq!(vertices(later, [1.0, 1.0, 8.0]), vec![[1.0, 3.0, 8.0]]);
        assert!(in_force(&f, -1.0).is_none());
    }

    #[test]
    fn distance_to_the_vertex_follows_the_target_and_the_formation() {
        let events = [
            assignment(0.0, &["hunter-0"], &[[1.0, 0.0, 0.0]]),
            assignment(0.1, &["hunter-0"], &[[0.0, 0.0, 3.0]]),
        ];
        let f = formations(&events);
        let track = |name: &str, p: Vec<[f64; 3]>| Track {
            name: name.into(),
            is_target: name == "target",
            tick: vec![0, 1],
            t: vec![0.0, 0.1],
            downwash_az: vec![0.0; 2],
            p,
        };
        let hunter = track("hunter-0", vec![[1.0, 0.0, 0.0], [0.0, 0.0, 0.0]]);
        let target = track("target", vec![[0.0; 3], [0.0, 0.0, 0.0]]);
        let d = vertex_distance(&hunter, &target, &f);
        assert_eq!(d, vec![(0.0, 0.0), (0.1, 3.0)]);
    }

    #[test]
    fn platonic_edges_are_the_shortest_pairs() {
        // Octahedron: 6 vertices, 12 edges (the three long diagonals left out).
        let oct = [
            [1.0, 0.0, 0.0],
            [-1.0, 0.0, 0.0],
            [0.0, 1.0, 0.0],
            [0.0, -1.0, 0.0],
            [0.0, 0.0, 1.0],
            [0.0, 0.0, -1.0],
        ];
        assert_eq!(edges(&oct).len(), 12);
        // Cube: 12 edges, no face or body diagonals.
        let cube: Vec<[f64; 3]> = (0..8)
            .map(|i| {
                let s = |b: i32| if i >> b & 1 == 1 { 1.0 } else { -1.0 };
                [s(0), s(1), s(2)]
            })
            .collect();
        assert_eq!(edges(&cube).len(), 12);
        // Regular tetrahedron: all 6 pairs.
        let tet = [
            [1.0, 1.0, 1.0],
            [1.0, -1.0, -1.0],
            [-1.0, 1.0, -1.0],
            [-1.0, -1.0, 1.0],
        ];
        assert_eq!(edges(&tet).len(), 6);
        assert_eq!(edges(&tet[..2]), vec![(0, 1)]);
    }
}
