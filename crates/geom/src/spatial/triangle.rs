//! Closest point on one triangle (f32), with barycentrics and the closest feature.

use parry3d::math::Vector;

/// Which feature of a triangle `(a, b, c)` the closest point lies on. Edges are numbered
/// 0 = AB, 1 = BC, 2 = AC.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) enum Feature {
    Vertex(u8),
    Edge(u8),
    Face,
}

/// Squared distance, barycentrics and feature of the point of triangle `abc` closest to `p`,
/// by Voronoi regions (Ericson, Real-Time Collision Detection §5.1.5). Degenerate triangles fall
/// back to the closest of their three edges.
#[inline]
pub(crate) fn closest_on_triangle(
    p: Vector,
    a: Vector,
    b: Vector,
    c: Vector,
) -> (f32, [f32; 3], Feature) {
    let (ab, ac, ap) = (b - a, c - a, p - a);
    let (d1, d2) = (ab.dot(ap), ac.dot(ap));
    if d1 <= 0.0 && d2 <= 0.0 {
        return (ap.length_squared(), [1.0, 0.0, 0.0], Feature::Vertex(0));
    }
    let bp = p - b;
    let (d3, d4) = (ab.dot(bp), ac.dot(bp));
    if d3 >= 0.0 && d4 <= d3 {
        return (bp.length_squared(), [0.0, 1.0, 0.0], Feature::Vertex(1));
    }
    let cp = p - c;
    let (d5, d6) = (ab.dot(cp), ac.dot(cp));
    if d6 >= 0.0 && d5 <= d6 {
        return (cp.length_squared(), [0.0, 0.0, 1.0], Feature::Vertex(2));
    }
    let vc = d1 * d4 - d3 * d2;
    let vb = d5 * d2 - d1 * d6;
    let va = d3 * d6 - d5 * d4;
    let sum = va + vb + vc;
    if vc <= 0.0 && d1 >= 0.0 && d3 <= 0.0 && d1 - d3 > 0.0 {
        let v = d1 / (d1 - d3);
        return ((ap - ab * v).length_squared(), [1.0 - v, v, 0.0], Feature::Edge(0));
    }
    if vb <= 0.0 && d2 >= 0.0 && d6 <= 0.0 && d2 - d6 > 0.0 {
        let w = d2 / (d2 - d6);
        return ((ap - ac * w).length_squared(), [1.0 - w, 0.0, w], Feature::Edge(2));
    }
    if va <= 0.0 && d4 - d3 >= 0.0 && d5 - d6 >= 0.0 && (d4 - d3) + (d5 - d6) > 0.0 {
        let w = (d4 - d3) / ((d4 - d3) + (d5 - d6));
        return ((bp - (c - b) * w).length_squared(), [0.0, 1.0 - w, w], Feature::Edge(1));
    }
    if sum > 0.0 && va >= 0.0 && vb >= 0.0 && vc >= 0.0 {
        let (u, v, w) = (va / sum, vb / sum, vc / sum);
        let q = a + ab * v + ac * w;
        return ((p - q).length_squared(), [u, v, w], Feature::Face);
    }
    degenerate(p, [a, b, c])
}

/// The closest point over the three edges of a (near-)degenerate triangle.
#[cold]
fn degenerate(p: Vector, t: [Vector; 3]) -> (f32, [f32; 3], Feature) {
    let mut best = (f32::INFINITY, [1.0, 0.0, 0.0], Feature::Vertex(0));
    for (e, (i, j)) in [(0usize, 1usize), (1, 2), (0, 2)].into_iter().enumerate() {
        let d = t[j] - t[i];
        let l2 = d.length_squared();
        let s = if l2 > 0.0 { ((p - t[i]).dot(d) / l2).clamp(0.0, 1.0) } else { 0.0 };
        let d2 = (p - (t[i] + d * s)).length_squared();
        if d2 < best.0 {
            let mut b = [0.0; 3];
            b[i] += 1.0 - s;
            b[j] += s;
            let f = if s == 0.0 {
                Feature::Vertex(i as u8)
            } else if s == 1.0 {
                Feature::Vertex(j as u8)
            } else {
                Feature::Edge(e as u8)
            };
            best = (d2, b, f);
        }
    }
    best
}
