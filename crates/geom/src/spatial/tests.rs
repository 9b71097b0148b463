//! Tests of the spatial module against brute force and analytic shapes.

use super::shapes::{cuboid, displaced_grid, uv_sphere};
use super::*;
use crate::mesh::TriMesh;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

type V = [f64; 3];

fn sub(a: V, b: V) -> V {
    [a[0] - b[0], a[1] - b[1], a[2] - b[2]]
}
fn dot(a: V, b: V) -> f64 {
    a[0] * b[0] + a[1] * b[1] + a[2] * b[2]
}
fn d64(p: [f32; 3]) -> V {
    p.map(f64::from)
}

/// Closest point on triangle abc to p by Voronoi regions (Ericson, Real-Time Collision Detection
/// §5.1.5), in f64; returns the barycentrics.
fn closest_on_triangle(p: V, a: V, b: V, c: V) -> [f64; 3] {
    let (ab, ac, ap) = (sub(b, a), sub(c, a), sub(p, a));
    let n = [
        ab[1] * ac[2] - ab[2] * ac[1],
        ab[2] * ac[0] - ab[0] * ac[2],
        ab[0] * ac[1] - ab[1] * ac[0],
    ];
    if dot(n, n) < 1e-24 {
        return closest_on_degenerate(p, [a, b, c]);
    }
    let (d1, d2) = (dot(ab, ap), dot(ac, ap));
    if d1 <= 0.0 && d2 <= 0.0 {
        return [1.0, 0.0, 0.0];
    }
    let bp = sub(p, b);
    let (d3, d4) = (dot(ab, bp), dot(ac, bp));
    if d3 >= 0.0 && d4 <= d3 {
        return [0.0, 1.0, 0.0];
    }
    let vc = d1 * d4 - d3 * d2;
    if vc <= 0.0 && d1 >= 0.0 && d3 <= 0.0 {
        let v = d1 / (d1 - d3);
        return [1.0 - v, v, 0.0];
    }
    let cp = sub(p, c);
    let (d5, d6) = (dot(ab, cp), dot(ac, cp));
    if d6 >= 0.0 && d5 <= d6 {
        return [0.0, 0.0, 1.0];
    }
    let vb = d5 * d2 - d1 * d6;
    if vb <= 0.0 && d2 >= 0.0 && d6 <= 0.0 {
        let w = d2 / (d2 - d6);
        return [1.0 - w, 0.0, w];
    }
    let va = d3 * d6 - d5 * d4;
    if va <= 0.0 && (d4 - d3) >= 0.0 && (d5 - d6) >= 0.0 {
        let w = (d4 - d3) / ((d4 - d3) + (d5 - d6));
        return [0.0, 1.0 - w, w];
    }
    let denom = 1.0 / (va + vb + vc);
    let (v, w) = (vb * denom, vc * denom);
    [1.0 - v - w, v, w]
}

/// Degenerate (collinear) triangle: the best point over its three edges.
fn closest_on_degenerate(p: V, t: [V; 3]) -> [f64; 3] {
    let mut best = (f64::INFINITY, [1.0, 0.0, 0.0]);
    for (i, j) in [(0, 1), (1, 2), (0, 2)] {
        let e = sub(t[j], t[i]);
        let s =
            if dot(e, e) > 0.0 { (dot(sub(p, t[i]), e) / dot(e, e)).clamp(0.0, 1.0) } else { 0.0 };
        let q = [0, 1, 2].map(|k| t[i][k] + s * e[k]);
        let d = dot(sub(p, q), sub(p, q));
        if d < best.0 {
            let mut b = [0.0; 3];
            b[i] += 1.0 - s;
            b[j] += s;
            best = (d, b);
        }
    }
    best.1
}

fn bary_point(m: &TriMesh, f: usize, b: [f64; 3]) -> V {
    let t = m.faces[f].map(|i| d64(m.vertices[i as usize]));
    [0, 1, 2].map(|k| b[0] * t[0][k] + b[1] * t[1][k] + b[2] * t[2][k])
}

/// Brute force: (distance, face) over all faces.
fn brute_closest(m: &TriMesh, p: [f32; 3]) -> (f64, usize) {
    let p = d64(p);
    let mut best = (f64::INFINITY, usize::MAX);
    for (f, tri) in m.faces.iter().enumerate() {
        let t = tri.map(|i| d64(m.vertices[i as usize]));
        let q = bary_point(m, f, closest_on_triangle(p, t[0], t[1], t[2]));
        let d = dot(sub(p, q), sub(p, q)).sqrt();
        if d < best.0 {
            best = (d, f);
        }
    }
    best
}

/// A random triangle soup with some shared vertices, in [-1, 1]^3.
fn random_mesh(rng: &mut ChaCha8Rng, nv: usize, nf: usize) -> TriMesh {
    let vertices = (0..nv).map(|_| [0; 3].map(|_: i32| rng.random_range(-1.0f32..1.0))).collect();
    let faces = (0..nf).map(|_| [0; 3].map(|_: i32| rng.random_range(0..nv as u32))).collect();
    TriMesh { vertices, faces, ..Default::default() }
}

fn random_points(rng: &mut ChaCha8Rng, n: usize, half: f32) -> Vec<[f32; 3]> {
    (0..n).map(|_| [0; 3].map(|_: i32| rng.random_range(-half..half))).collect()
}

fn check_against_brute(m: &TriMesh, index: &MeshIndex, queries: &[[f32; 3]]) {
    let got = index.closest_many(queries);
    for (q, c) in queries.iter().zip(&got) {
        let (d, f) = brute_closest(m, *q);
        assert!(
            (f64::from(c.distance) - d).abs() < 1e-5,
            "query {q:?}: {} vs brute {d}",
            c.distance
        );
        // The reported point lies on the reported face at the reported barycentrics.
        let b = c.bary.map(f64::from);
        assert!(b.iter().all(|&x| x >= -1e-6) && (b.iter().sum::<f64>() - 1.0).abs() < 1e-5);
        let on_face = bary_point(m, c.face as usize, b);
        let pt = d64(c.point);
        assert!(dot(sub(on_face, pt), sub(on_face, pt)).sqrt() < 1e-5, "bary/point mismatch");
        // The same distance from the reported face in f64 (face may differ from brute force on ties).
        let t = m.faces[c.face as usize].map(|i| d64(m.vertices[i as usize]));
        let qb = bary_point(m, c.face as usize, closest_on_triangle(d64(*q), t[0], t[1], t[2]));
        let df = dot(sub(d64(*q), qb), sub(d64(*q), qb)).sqrt();
        assert!(
            (df - d).abs() < 1e-5,
            "face {} is not a closest face ({df} vs {d}, brute {f})",
            c.face
        );
    }
}

#[test]
fn closest_point_equals_brute_force_on_random_meshes() {
    let mut rng = ChaCha8Rng::seed_from_u64(7);
    for trial in 0..4 {
        let m = random_mesh(&mut rng, 60 + 20 * trial, 150);
        let index = MeshIndex::new(&m).unwrap();
        let mut queries = random_points(&mut rng, 300, 1.5);
        check_against_brute(&m, &index, &queries);
        // The warm-started, reordered batch equals one-by-one queries; a NaN query stays INVALID.
        queries[17][0] = f32::NAN;
        let many = index.closest_many(&queries);
        for (q, c) in queries.iter().zip(&many) {
            let one = index.closest(*q);
            assert_eq!(one.is_valid(), c.is_valid());
            assert!(!one.is_valid() || (one.distance - c.distance).abs() <= 1e-7);
        }
        assert!(!many[17].is_valid());
    }
}

#[test]
fn refit_gives_the_same_answers_as_a_fresh_build() {
    let mut rng = ChaCha8Rng::seed_from_u64(11);
    let m0 = random_mesh(&mut rng, 80, 200);
    let mut index = MeshIndex::new(&m0).unwrap();
    // A large non-rigid motion, so stale boxes would give wrong answers.
    let mut m1 = m0.clone();
    for v in &mut m1.vertices {
        *v = [v[0] * 1.7 + 0.3 * v[1], v[1] + 0.8 * v[0] * v[0], -v[2] + 0.5];
    }
    index.refit(&m1.vertices).unwrap();
    let fresh = MeshIndex::new(&m1).unwrap();
    let queries = random_points(&mut rng, 400, 2.0);
    let (a, b) = (index.closest_many(&queries), fresh.closest_many(&queries));
    for (x, y) in a.iter().zip(&b) {
        assert!((x.distance - y.distance).abs() < 1e-6);
    }
    check_against_brute(&m1, &index, &queries);
    // Wrong count or NaN: an error, and the index is unchanged.
    assert!(index.refit(&m1.vertices[1..]).is_err());
    let mut bad = m1.vertices.clone();
    bad[3][1] = f32::NAN;
    assert!(index.refit(&bad).is_err());
    assert_eq!(index.closest_many(&queries), a);
}

#[test]
fn inside_outside_of_a_sphere() {
    let r = 0.5f32;
    let m = uv_sphere([0.1, -0.2, 2.0], r, 40, 60);
    let index = MeshIndex::new(&m).unwrap();
    assert!(index.is_closed());
    let mut rng = ChaCha8Rng::seed_from_u64(3);
    // The mesh is inscribed; its chord sagitta is below 1 mm here, skip a 2 mm shell.
    let mut n_in = 0;
    for _ in 0..2000 {
        let p = random_points(&mut rng, 1, 0.9)[0];
        let q = [p[0] + 0.1, p[1] - 0.2, p[2] + 2.0];
        let dist_c = d64(p).iter().map(|c| c * c).sum::<f64>().sqrt();
        if (dist_c - f64::from(r)).abs() < 2e-3 {
            continue;
        }
        let inside = dist_c < f64::from(r);
        n_in += usize::from(inside);
        assert_eq!(index.contains(q), inside, "{q:?}");
        let sd = index.signed_distance(q);
        assert!((f64::from(sd) - (dist_c - f64::from(r))).abs() < 2e-3, "sd {sd} at {dist_c}");
        let w = index.winding_number(q);
        assert!((w - if inside { 1.0 } else { 0.0 }).abs() < 1e-6, "winding {w}");
    }
    assert!(n_in > 100);
}

#[test]
fn inside_outside_of_a_cube_incl_edge_and_vertex_regions() {
    let m = cuboid([-1.0, -0.5, 0.5], [1.0, 0.5, 1.5]);
    let index = MeshIndex::new(&m).unwrap();
    assert!(index.is_closed());
    let mut rng = ChaCha8Rng::seed_from_u64(5);
    for _ in 0..3000 {
        let q = [
            rng.random_range(-2.0f32..2.0),
            rng.random_range(-1.5..1.5),
            rng.random_range(-0.5..2.5),
        ];
        // Analytic signed distance of a box.
        let c = [0.0f64, 0.0, 1.0];
        let h = [1.0f64, 0.5, 0.5];
        let d: Vec<f64> = (0..3).map(|k| (f64::from(q[k]) - c[k]).abs() - h[k]).collect();
        let outside = d.iter().map(|x| x.max(0.0).powi(2)).sum::<f64>().sqrt();
        let inside = d.iter().cloned().fold(f64::MIN, f64::max).min(0.0);
        let sd = outside + inside;
        if sd.abs() < 1e-5 {
            continue;
        }
        assert_eq!(index.contains(q), sd < 0.0, "{q:?} sd {sd}");
        assert!((f64::from(index.signed_distance(q)) - sd).abs() < 1e-5);
    }
    // Just outside a corner and an edge, where a face-normal sign test would fail.
    assert!(!index.contains([1.01, 0.51, 1.51]));
    assert!(!index.contains([1.01, 0.0, 1.51]));
    assert!(index.contains([0.99, 0.49, 1.49]));
}

#[test]
fn mesh_index_rejects_bad_meshes_and_bad_queries() {
    assert!(MeshIndex::new(&TriMesh::default()).is_err());
    let mut m = cuboid([0.0; 3], [1.0; 3]);
    m.faces[2][1] = 8;
    assert!(MeshIndex::new(&m).is_err());
    let mut m = cuboid([0.0; 3], [1.0; 3]);
    m.vertices[0][2] = f32::INFINITY;
    assert!(MeshIndex::new(&m).is_err());
    let index = MeshIndex::new(&cuboid([0.0; 3], [1.0; 3])).unwrap();
    let c = index.closest([f32::NAN, 0.0, 0.0]);
    assert!(!c.is_valid() && c.distance.is_nan());
    assert!(index.signed_distance([0.0, f32::NAN, 0.0]).is_nan());
    assert!(!index.contains([0.5, 0.5, f32::NAN]));
    // Degenerate faces are fine, and an open grid is reported as not closed.
    let mut g = displaced_grid(5, 1.0, 2.0, 0.1);
    g.faces.push([0, 0, 1]);
    let gi = MeshIndex::new(&g).unwrap();
    assert!(!gi.is_closed());
    check_against_brute(&g, &gi, &random_points(&mut ChaCha8Rng::seed_from_u64(1), 50, 1.5));
}

#[test]
fn shapes_are_closed_and_outward() {
    for m in [uv_sphere([0.0; 3], 1.0, 6, 8), cuboid([0.0; 3], [1.0, 2.0, 3.0])] {
        let vol: f64 = m
            .faces
            .iter()
            .map(|f| {
                let [a, b, c] = f.map(|i| d64(m.vertices[i as usize]));
                dot(
                    a,
                    [
                        b[1] * c[2] - b[2] * c[1],
                        b[2] * c[0] - b[0] * c[2],
                        b[0] * c[1] - b[1] * c[0],
                    ],
                ) / 6.0
            })
            .sum();
        assert!(vol > 0.0);
        assert!(MeshIndex::new(&m).unwrap().is_closed());
    }
    let s = uv_sphere([0.0; 3], 1.0, 100, 140);
    assert_eq!((s.vertices.len(), s.faces.len()), (13862, 27720));
    assert!((cuboid([0.0; 3], [1.0, 2.0, 3.0]).faces.len()) == 12);
}

#[test]
fn point_index_matches_brute_force() {
    let mut rng = ChaCha8Rng::seed_from_u64(21);
    let pts = random_points(&mut rng, 2000, 1.0);
    let index = PointIndex::new(&pts).unwrap();
    let queries = random_points(&mut rng, 200, 1.3);
    let dist = |a: [f32; 3], b: [f32; 3]| dot(sub(d64(a), d64(b)), sub(d64(a), d64(b))).sqrt();
    let nearest = index.nearest_many(&queries);
    for (q, &(i, d)) in queries.iter().zip(&nearest) {
        let mut all: Vec<(f64, usize)> =
            pts.iter().enumerate().map(|(k, &p)| (dist(*q, p), k)).collect();
        all.sort_by(|a, b| a.0.total_cmp(&b.0));
        assert!(
            (f64::from(d) - all[0].0).abs() < 1e-5 && (dist(*q, pts[i]) - all[0].0).abs() < 1e-6
        );
        let k = index.knn(*q, 7);
        assert_eq!(k.len(), 7);
        for (j, &(kj, dj)) in k.iter().enumerate() {
            assert!((f64::from(dj) - all[j].0).abs() < 1e-5, "rank {j}");
            assert!((dist(*q, pts[kj]) - all[j].0).abs() < 1e-5);
        }
        let r = 0.15f32;
        let mut w: Vec<usize> = index.within(*q, r).into_iter().map(|x| x.0).collect();
        w.sort();
        let mut bw: Vec<usize> = all.iter().filter(|x| x.0 <= f64::from(r)).map(|x| x.1).collect();
        bw.sort();
        // Points within float rounding of the radius may go either way.
        let borderline = all.iter().filter(|x| (x.0 - f64::from(r)).abs() < 1e-6).count();
        assert!(w.len().abs_diff(bw.len()) <= borderline && (borderline > 0 || w == bw));
    }
    assert_eq!(index.knn(queries[0], 0), vec![]);
    assert_eq!(index.knn(queries[0], 5000).len(), 2000);
    assert_eq!(index.nearest([f32::NAN, 0.0, 0.0]).0, usize::MAX);
    assert!(index.within([0.0; 3], -1.0).is_empty());
    assert!(PointIndex::new(&[]).is_err());
    assert!(PointIndex::new(&[[0.0, f32::NAN, 0.0]]).is_err());
}

#[test]
fn voxel_grid_marks_the_nearest_grid_point() {
    let mut rng = ChaCha8Rng::seed_from_u64(9);
    let res = 7;
    let mut g = VoxelGrid::new(-1.0, 1.0, res, 2).unwrap();
    let pts = random_points(&mut rng, 300, 1.4); // some outside the cube
    g.insert_points(0, &pts).unwrap();
    g.insert_points(1, &pts[..40]).unwrap();
    // Brute force over all grid points, positions from numpy.linspace semantics.
    let lin: Vec<f64> = (0..res).map(|i| -1.0 + 2.0 * i as f64 / (res - 1) as f64).collect();
    let mut truth = vec![vec![false; res * res * res]; 2];
    for (k, p) in pts.iter().enumerate() {
        let mut best = (f64::INFINITY, 0);
        for ix in 0..res {
            for iy in 0..res {
                for iz in 0..res {
                    let gp = [lin[ix], lin[iy], lin[iz]];
                    let d = dot(sub(d64(*p), gp), sub(d64(*p), gp));
                    if d < best.0 {
                        best = (d, ix * res * res + iy * res + iz);
                    }
                }
            }
        }
        truth[0][best.1] = true;
        if k < 40 {
            truth[1][best.1] = true;
        }
    }
    assert_eq!(g.channel(0).unwrap(), &truth[0][..]);
    assert_eq!(g.channel(1).unwrap(), &truth[1][..]);
    assert_eq!(g.count(0), truth[0].iter().filter(|&&b| b).count());
    assert!(g.count(1) <= 40 && g.count(1) > 0);
    // Conversions.
    let i = g.flat(2, 5, 6);
    assert_eq!(i, 2 * 49 + 5 * 7 + 6);
    assert_eq!(g.unflat(i), [2, 5, 6]);
    let gp = g.grid_point([2, 5, 6]);
    assert_eq!(g.nearest_index(gp), Some([2, 5, 6]));
    let w = g.world_to_grid([0.1, -0.3, 0.7]);
    let back = g.grid_to_world(w);
    assert!((back[0] - 0.1).abs() < 1e-6 && (back[2] - 0.7).abs() < 1e-6);
    assert!((w[0] - (1.1 / 2.0 * 6.0)).abs() < 1e-6);
    // packbits: flat index 0 is the MSB of byte 0.
    let mut h = VoxelGrid::new(0.0, 1.0, 2, 1).unwrap();
    h.insert_points(0, &[[0.0, 0.0, 0.0], [1.0, 1.0, 1.0]]).unwrap();
    assert_eq!(h.packbits(0), Some(vec![0b1000_0001]));
    // Bad input.
    assert!(g.insert_points(2, &pts).is_err());
    assert!(g.insert_points(0, &[[0.0, f32::NAN, 0.0]]).is_err());
    assert!(VoxelGrid::new(1.0, 1.0, 8, 1).is_err() && VoxelGrid::new(0.0, 1.0, 1, 1).is_err());
}
