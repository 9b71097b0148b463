//! Mesh tests: analytic areas and normals, validation errors, degenerate faces, sampling
//! determinism, area weighting and uniformity.

use behave_geom::{GeomError, Rigid, TriMesh};

fn octahedron() -> TriMesh {
    let v = vec![
        [1.0, 0.0, 0.0],
        [-1.0, 0.0, 0.0],
        [0.0, 1.0, 0.0],
        [0.0, -1.0, 0.0],
        [0.0, 0.0, 1.0],
        [0.0, 0.0, -1.0],
    ];
    // Counter-clockwise seen from outside.
    let f = vec![
        [0, 2, 4],
        [2, 1, 4],
        [1, 3, 4],
        [3, 0, 4],
        [2, 0, 5],
        [1, 2, 5],
        [3, 1, 5],
        [0, 3, 5],
    ];
    TriMesh::new(v, f)
}

#[test]
fn areas_normals_bounds_of_an_octahedron() {
    let m = octahedron();
    m.validate().unwrap();
    // Eight equilateral triangles with side √2: area √3/4 · 2 each.
    let a = 3f64.sqrt() / 2.0;
    for fa in m.face_areas() {
        assert!((fa as f64 - a).abs() < 1e-6);
    }
    assert!((m.area() - 8.0 * a).abs() < 1e-6);
    // Outward face normals are (±1, ±1, ±1)/√3 pointing away from the centre.
    let s = 1.0 / 3f32.sqrt();
    for (f, n) in m.faces.iter().zip(m.face_normals()) {
        let c: [f32; 3] = std::array::from_fn(|k| {
            f.iter().map(|&i| m.vertices[i as usize][k]).sum::<f32>() / 3.0
        });
        for k in 0..3 {
            assert!((n[k] - c[k].signum() * s).abs() < 1e-6, "{n:?} at {c:?}");
        }
    }
    // By symmetry every vertex normal is the vertex direction.
    for (v, n) in m.vertices.iter().zip(m.vertex_normals()) {
        for k in 0..3 {
            assert!((n[k] - v[k]).abs() < 1e-6);
        }
    }
    assert_eq!(m.bounds(), ([-1.0; 3], [1.0; 3]));
    assert_eq!(TriMesh::default().bounds().0, [f32::INFINITY; 3]);
    assert!(m.degenerate_faces().is_empty());
    // Transforming by a rigid motion keeps the area.
    let t = Rigid::from_axis_angle(
        &behave_geom::nalgebra::Vector3::new(0.3, 1.0, -0.2),
        [1.0, 2.0, 3.0].into(),
    );
    let mt = m.transformed(&t);
    assert!((mt.area() - m.area()).abs() < 1e-5);
    assert!((mt.centroid()[1] - 2.0).abs() < 1e-6);
}

#[test]
fn validation_names_vertex_and_face() {
    let mut m = octahedron();
    m.vertices[3][1] = f32::NAN;
    match m.validate() {
        Err(GeomError::Field { field, .. }) => assert_eq!(field, "vertex 3"),
        other => panic!("{other:?}"),
    }
    let mut m = octahedron();
    m.faces[5][2] = 6;
    match m.validate() {
        Err(GeomError::Field { field, .. }) => assert_eq!(field, "face 5"),
        other => panic!("{other:?}"),
    }
    let mut m = octahedron();
    m.colors = Some(vec![[0, 0, 0]; 5]);
    assert!(m.validate().is_err());
}

#[test]
fn degenerate_faces_are_allowed_but_reported() {
    let mut m = octahedron();
    m.vertices.push([0.5, 0.5, 0.0]); // on the segment between vertices 0 and 2
    m.faces.push([0, 0, 1]); // repeated index
    m.faces.push([0, 2, 6]); // collinear
    m.validate().unwrap();
    assert_eq!(m.degenerate_faces(), vec![8, 9]);
    assert_eq!(m.face_normals()[8], [0.0; 3]);
    assert_eq!(m.face_areas()[9], 0.0);
}

#[test]
fn sampling_is_deterministic_and_on_the_surface() {
    let m = octahedron();
    let a = m.sample_surface(500, 42);
    let b = m.sample_surface(500, 42);
    let c = m.sample_surface(500, 43);
    assert_eq!(a, b);
    assert_ne!(a.points, c.points);
    assert_eq!(a.points.len(), 500);
    for i in 0..500 {
        let f = m.faces[a.faces[i] as usize];
        let w = a.barys[i];
        assert!(w.iter().all(|&x| x >= 0.0) && (w.iter().sum::<f32>() - 1.0).abs() < 1e-6);
        for k in 0..3 {
            let p: f32 = (0..3).map(|j| w[j] * m.vertices[f[j] as usize][k]).sum();
            assert!((p - a.points[i][k]).abs() < 1e-6);
        }
        // On the octahedron |x| + |y| + |z| = 1.
        assert!((a.points[i].iter().map(|x| x.abs()).sum::<f32>() - 1.0).abs() < 1e-6);
    }
    assert!(
        TriMesh::new(vec![[0.0; 3]; 3], vec![[0, 1, 2]]).sample_surface(10, 1).points.is_empty()
    );
    assert!(TriMesh::default().sample_surface(10, 1).points.is_empty());
}

#[test]
fn sampling_is_area_weighted_and_uniform() {
    // Two right triangles with areas 0.5 and 1.5, plus a degenerate one that must never be chosen.
    let m = TriMesh::new(
        vec![
            [0.0, 0.0, 0.0],
            [1.0, 0.0, 0.0],
            [0.0, 1.0, 0.0],
            [2.0, 0.0, 1.0],
            [5.0, 0.0, 1.0],
            [2.0, 1.0, 1.0],
            [9.0, 9.0, 9.0],
        ],
        vec![[0, 1, 2], [6, 6, 6], [3, 4, 5]],
    );
    let n = 40_000;
    let s = m.sample_surface(n, 7);
    let counts = [0, 1, 2].map(|f| s.faces.iter().filter(|&&x| x == f).count() as f64 / n as f64);
    assert!(
        (counts[0] - 0.25).abs() < 0.01 && counts[1] == 0.0 && (counts[2] - 0.75).abs() < 0.01,
        "{counts:?}"
    );
    // Uniform in the unit triangle: the 4 midpoint sub-triangles get a quarter each, the mean is the centroid.
    let pts: Vec<[f32; 3]> =
        s.points.iter().zip(&s.faces).filter(|(_, f)| **f == 0).map(|(p, _)| *p).collect();
    let k = pts.len() as f64;
    let mut sub = [0.0; 4];
    let mut mean = [0.0; 2];
    for p in &pts {
        let (x, y) = (p[0] as f64, p[1] as f64);
        mean[0] += x / k;
        mean[1] += y / k;
        let idx = if x + y > 0.5 && x < 0.5 && y < 0.5 {
            3
        } else if x >= 0.5 {
            1
        } else if y >= 0.5 {
            2
        } else {
            0
        };
        sub[idx] += 1.0 / k;
    }
    for q in sub {
        assert!((q - 0.25).abs() < 0.02, "{sub:?}");
    }
    assert!((mean[0] - 1.0 / 3.0).abs() < 0.01 && (mean[1] - 1.0 / 3.0).abs() < 0.01, "{mean:?}");
}
