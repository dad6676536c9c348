//! Is a point inside the convex hull of a few dozen others? The capture check's question.
//!
//! The answer is defined by the enumeration [`inside_by_enumeration`] (every plane through three
//! of the points with all the others on one side, within 1e-9 m, is a face; inside means four or
//! more faces and the point on the inner side of each, within 1e-9 m). That is O(n⁴): at 64
//! hunters it was a quarter of a run. [`inside_convex_hull`] gives the same yes/no faster:
//!
//! 1. It builds the hull incrementally (O(n·F), F ≤ 2n − 4 faces), verifies the result (a closed,
//!    consistently oriented surface, every face supporting every point within 1e-9 of the scale)
//!    and measures the point's slack against its faces.
//! 2. "No" is answered only with a witness the enumeration itself would find: a triple that
//!    the enumeration's own arithmetic accepts as a face and the point violates.
//! 3. "Yes" is answered only when the point is deeper than 1e-6 of the scale inside every face:
//!    a ball of that radius around it lies in the hull, so no supporting plane of the points can
//!    cut it off (rounding is below 1e-14 of the scale), and four of the hull's triangles, checked
//!    with the enumeration's arithmetic, prove that it counts four faces.
//! 4. Anything else — non-finite input, a hull flat or thin within 1e-6 of the scale, a point
//!    near the surface, a verification that fails — is answered by the enumeration.
//!
//! Hand-written: the answer must be the enumeration's, tolerances included, which no hull crate
//! gives; what a crate would add (a robust hull of thousands of points) is not needed for 64.

use super::Vec3;

/// The enumeration's tolerance (m): a point within it of a plane is on the plane.
const FACE_EPS: f64 = 1e-9;
/// Visibility tolerance of the incremental build, relative to the scale.
const BUILD_EPS: f64 = 1e-10;
/// Every point must be on the inner side of every built face within this, relative to the scale.
const VERIFY_EPS: f64 = 1e-9;
/// Up to this many points the enumeration itself is the faster (`benches/geometry.rs`: 0.7 µs
/// against 5 µs at 8 points, 6.6 against 5.0 at 16).
const ENUMERATE_UP_TO: usize = 12;
/// How deep inside (or outside) the point must be for the fast answer, relative to the scale;
/// also the least extent of the initial tetrahedron.
const MARGIN: f64 = 1e-6;

/// The faces of the convex hull of `points`: every plane through three of them with all the
/// others on one side, as (unit outward normal n, offset d) with n·x ≤ d for every point. A face
/// of more than three points appears more than once. Empty when the points are all coplanar.
///
/// O(n⁴): the definition [`inside_convex_hull`] answers by, for tests and small sets.
pub fn hull_faces(points: &[Vec3]) -> Vec<(Vec3, f64)> {
    let n = points.len();
    let mut faces = Vec::new();
    for i in 0..n {
        for j in i + 1..n {
            for k in j + 1..n {
                faces.extend(enumerated_face(points, [i, j, k]));
            }
        }
    }
    faces
}

/// The enumeration's judgement of the triple `i < j < k`: its face (n, d), or `None` if it is
/// degenerate, not a supporting plane, or has every point on it.
fn enumerated_face(points: &[Vec3], [i, j, k]: [usize; 3]) -> Option<(Vec3, f64)> {
    let normal = (points[j] - points[i]).cross(&(points[k] - points[i]));
    let len = normal.norm();
    if len < 1e-9 {
        return None;
    }
    let normal = normal / len;
    let side = |q: &Vec3| normal.dot(&(q - points[i]));
    let pos = points.iter().any(|q| side(q) > FACE_EPS);
    let neg = points.iter().any(|q| side(q) < -FACE_EPS);
    match (pos, neg) {
        (true, false) => Some((-normal, -normal.dot(&points[i]))),
        (false, true) => Some((normal, normal.dot(&points[i]))),
        _ => None, // not a supporting plane, or everything on it (coplanar)
    }
}

/// Does `p` satisfy the face (n, d), as the enumeration tests it?
fn satisfies(p: &Vec3, (n, d): &(Vec3, f64)) -> bool {
    n.dot(p) <= d + 1e-9
}

/// The definition: four or more enumerated faces and `p` on the inner side of each.
pub(crate) fn inside_by_enumeration(p: &Vec3, points: &[Vec3]) -> bool {
    if points.len() < 4 {
        return false;
    }
    let faces = hull_faces(points);
    faces.len() >= 4 && faces.iter().all(|f| satisfies(p, f))
}

/// Is `p` inside the convex hull of `points` (four or more, not all coplanar)? The answer of
/// [`inside_by_enumeration`]: by the enumeration itself up to `ENUMERATE_UP_TO` points, beyond
/// in O(n·F) unless `p` is within 1e-6 of the scale of the surface or the points are nearly
/// flat (see the module's comment).
pub fn inside_convex_hull(p: &Vec3, points: &[Vec3]) -> bool {
    if points.len() <= ENUMERATE_UP_TO {
        return inside_by_enumeration(p, points);
    }
    fast_answer(p, points).unwrap_or_else(|| inside_by_enumeration(p, points))
}

/// The answer when it can be proven cheaply, else `None`.
pub(crate) fn fast_answer(p: &Vec3, points: &[Vec3]) -> Option<bool> {
    let finite = |q: &Vec3| q.iter().all(|c| c.is_finite());
    if !finite(p) || !points.iter().all(finite) {
        return None;
    }
    if flat_on_an_axis(points) {
        return Some(false);
    }
    let scale = points
        .iter()
        .chain([p])
        .map(|q| q.amax())
        .fold(1.0, f64::max);
    let faces = build(points, scale)?;
    let planes = verified_planes(points, &faces, scale)?;
    let slack: Vec<f64> = planes.iter().map(|(n, d)| d - n.dot(p)).collect();
    let least = slack.iter().copied().fold(f64::INFINITY, f64::min);
    let margin = MARGIN * scale;
    if least >= margin {
        // Deep inside: no supporting plane cuts `p` off; the enumeration must also count four.
        let mut seen: Vec<[usize; 3]> = Vec::with_capacity(4);
        for f in &faces {
            let t = sorted(*f);
            if !seen.contains(&t) && enumerated_face(points, t).is_some() {
                seen.push(t);
                if seen.len() == 4 {
                    return Some(true);
                }
            }
        }
        return None;
    }
    if least <= -margin {
        // Outside: a face the enumeration accepts and `p` violates settles it.
        for (f, s) in faces.iter().zip(&slack) {
            if *s <= -margin
                && let Some(face) = enumerated_face(points, sorted(*f))
                && !satisfies(p, &face)
            {
                return Some(false);
            }
        }
    }
    None
}

/// All points share their x, their y or their z, bit for bit: every difference then has that
/// coordinate exactly 0, so every enumerated normal is exactly along that axis and every point
/// exactly on every plane. The enumeration finds no face.
fn flat_on_an_axis(points: &[Vec3]) -> bool {
    (0..3).any(|axis| {
        let first = points[0][axis].to_bits();
        points.iter().all(|q| q[axis].to_bits() == first)
    })
}

/// `x > least`, false for NaN.
fn exceeds(x: f64, least: f64) -> bool {
    x > least
}

fn sorted(mut t: [usize; 3]) -> [usize; 3] {
    t.sort_unstable();
    t
}

/// Unit normal and offset of the plane through `t`, oriented by the winding, if not degenerate.
fn plane(points: &[Vec3], t: [usize; 3], scale: f64) -> Option<(Vec3, f64)> {
    let [a, b, c] = t.map(|i| points[i]);
    let n = (b - a).cross(&(c - a));
    let len = n.norm();
    if !exceeds(len, 1e-12 * scale * scale) {
        return None;
    }
    let n = n / len;
    Some((n, n.dot(&a)))
}

/// Four points spanning a tetrahedron at least `MARGIN · scale` in every extent, wound so that
/// the faces `[a, b, c]`, `[a, d, b]`, `[a, c, d]`, `[b, d, c]` face outward.
fn initial_tetrahedron(points: &[Vec3], scale: f64) -> Option<[usize; 4]> {
    let least = MARGIN * scale;
    let argmax = |f: &dyn Fn(&Vec3) -> f64| {
        let mut best = (0, f64::NEG_INFINITY);
        for (i, q) in points.iter().enumerate() {
            let v = f(q);
            if v > best.1 {
                best = (i, v);
            }
        }
        best
    };
    let a = 0;
    let pa = points[a];
    let (b, ab) = argmax(&|q| (q - pa).norm());
    if !exceeds(ab, least) {
        return None;
    }
    let axis = (points[b] - pa) / ab;
    let (c, off_line) = argmax(&|q| (q - pa).cross(&axis).norm());
    if !exceeds(off_line, least) {
        return None;
    }
    let (n, _) = plane(points, [a, b, c], scale)?;
    let (d, off_plane) = argmax(&|q| n.dot(&(q - pa)).abs());
    if !exceeds(off_plane, least) {
        return None;
    }
    let volume = n.dot(&(points[d] - pa));
    Some(if volume < 0.0 {
        [a, b, c, d]
    } else {
        [a, c, b, d]
    })
}

/// The hull's triangles, outward-wound, by incremental construction: each point in turn
/// replaces the faces it sees (beyond `BUILD_EPS · scale`) by a fan from the horizon.
fn build(points: &[Vec3], scale: f64) -> Option<Vec<[usize; 3]>> {
    let [a, b, c, d] = initial_tetrahedron(points, scale)?;
    let mut faces = vec![[a, b, c], [a, d, b], [a, c, d], [b, d, c]];
    let mut planes = faces
        .iter()
        .map(|f| plane(points, *f, scale))
        .collect::<Option<Vec<_>>>()?;
    let tol = BUILD_EPS * scale;
    let mut visible: Vec<bool> = Vec::new();
    let mut edges: Vec<(usize, usize)> = Vec::new();
    for (q, pq) in points.iter().enumerate() {
        if [a, b, c, d].contains(&q) {
            continue;
        }
        visible.clear();
        visible.extend(planes.iter().map(|(n, off)| n.dot(pq) - off > tol));
        if !visible.contains(&true) {
            continue;
        }
        edges.clear();
        for (f, _) in faces.iter().zip(&visible).filter(|(_, v)| **v) {
            edges.extend([(f[0], f[1]), (f[1], f[2]), (f[2], f[0])]);
        }
        let mut kept = 0;
        for i in 0..faces.len() {
            if !visible[i] {
                faces[kept] = faces[i];
                planes[kept] = planes[i];
                kept += 1;
            }
        }
        faces.truncate(kept);
        planes.truncate(kept);
        for &(u, v) in &edges {
            if !edges.contains(&(v, u)) {
                faces.push([u, v, q]);
                planes.push(plane(points, [u, v, q], scale)?);
            }
        }
    }
    Some(faces)
}

/// The faces' planes, if the faces close up into one consistently wound surface (every directed
/// edge once, its reverse once) and every point lies inside every face within `VERIFY_EPS`.
fn verified_planes(points: &[Vec3], faces: &[[usize; 3]], scale: f64) -> Option<Vec<(Vec3, f64)>> {
    if faces.len() < 4 {
        return None;
    }
    let mut edges: Vec<(usize, usize)> = faces
        .iter()
        .flat_map(|f| [(f[0], f[1]), (f[1], f[2]), (f[2], f[0])])
        .collect();
    edges.sort_unstable();
    let closed = edges.windows(2).all(|w| w[0] != w[1])
        && edges
            .iter()
            .all(|&(u, v)| u != v && edges.binary_search(&(v, u)).is_ok());
    if !closed {
        return None;
    }
    let tol = VERIFY_EPS * scale;
    let planes = faces
        .iter()
        .map(|f| plane(points, *f, scale))
        .collect::<Option<Vec<_>>>()?;
    let supporting = planes
        .iter()
        .all(|(n, d)| points.iter().all(|q| n.dot(q) - d <= tol));
    supporting.then_some(planes)
}

#[cfg(test)]
mod tests;
