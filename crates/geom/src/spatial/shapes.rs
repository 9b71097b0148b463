//! Analytic triangle meshes (closed, outward counter-clockwise) for tests and benchmarks.

use crate::mesh::TriMesh;

fn mesh(vertices: Vec<[f32; 3]>, faces: Vec<[u32; 3]>) -> TriMesh {
    TriMesh { vertices, faces, ..Default::default() }
}

/// A closed UV sphere of `radius` metres centred at `centre`: `n_lat >= 2` latitude bands
/// (poles included as single vertices) and `n_lon >= 3` longitudes. Vertices lie exactly on the
/// sphere; `(n_lat - 1) * n_lon + 2` vertices, `2 * n_lon * (n_lat - 1)` faces.
/// `n_lat = 100, n_lon = 140` gives 13 862 vertices and 27 720 faces (a body-sized mesh).
pub fn uv_sphere(centre: [f32; 3], radius: f32, n_lat: usize, n_lon: usize) -> TriMesh {
    let (n_lat, n_lon) = (n_lat.max(2), n_lon.max(3));
    let r = f64::from(radius);
    let at = |x: f64, y: f64, z: f64| {
        [
            (f64::from(centre[0]) + r * x) as f32,
            (f64::from(centre[1]) + r * y) as f32,
            (f64::from(centre[2]) + r * z) as f32,
        ]
    };
    let mut v = vec![at(0.0, 0.0, 1.0)];
    for i in 1..n_lat {
        let th = std::f64::consts::PI * i as f64 / n_lat as f64;
        for j in 0..n_lon {
            let ph = std::f64::consts::TAU * j as f64 / n_lon as f64;
            v.push(at(th.sin() * ph.cos(), th.sin() * ph.sin(), th.cos()));
        }
    }
    v.push(at(0.0, 0.0, -1.0));
    let south = (v.len() - 1) as u32;
    let ring = |i: usize, j: usize| (1 + (i - 1) * n_lon + j % n_lon) as u32;
    let mut f = Vec::with_capacity(2 * n_lon * (n_lat - 1));
    for j in 0..n_lon {
        f.push([0, ring(1, j), ring(1, j + 1)]);
    }
    for i in 1..n_lat - 1 {
        for j in 0..n_lon {
            let (a, b, c, d) = (ring(i, j), ring(i, j + 1), ring(i + 1, j), ring(i + 1, j + 1));
            f.push([a, c, d]);
            f.push([a, d, b]);
        }
    }
    for j in 0..n_lon {
        f.push([south, ring(n_lat - 1, j + 1), ring(n_lat - 1, j)]);
    }
    mesh(v, f)
}

/// The closed axis-aligned box `[min, max]` as 8 vertices and 12 triangles.
pub fn cuboid(min: [f32; 3], max: [f32; 3]) -> TriMesh {
    let c = |i: usize| {
        [
            if i & 1 == 0 { min[0] } else { max[0] },
            if i & 2 == 0 { min[1] } else { max[1] },
            if i & 4 == 0 { min[2] } else { max[2] },
        ]
    };
    let v = (0..8).map(c).collect();
    // Each quad counter-clockwise seen from outside.
    let quads = [
        [0, 2, 3, 1], // z = min
        [4, 5, 7, 6], // z = max
        [0, 1, 5, 4], // y = min
        [2, 6, 7, 3], // y = max
        [0, 4, 6, 2], // x = min
        [1, 3, 7, 5], // x = max
    ];
    let f = quads.iter().flat_map(|q| [[q[0], q[1], q[2]], [q[0], q[2], q[3]]]).collect();
    mesh(v, f)
}

/// A height field `z = z0 + amplitude * sin(kx) * cos(ky)` over `[-half, half]²` with `n × n`
/// vertices (open, normals towards −z, i.e. towards a camera at the origin looking down +z).
pub fn displaced_grid(n: usize, half: f32, z0: f32, amplitude: f32) -> TriMesh {
    let n = n.max(2);
    let mut v = Vec::with_capacity(n * n);
    for iy in 0..n {
        for ix in 0..n {
            let x = -half + 2.0 * half * ix as f32 / (n - 1) as f32;
            let y = -half + 2.0 * half * iy as f32 / (n - 1) as f32;
            let k = std::f32::consts::PI * 3.0 / half;
            v.push([x, y, z0 + amplitude * (k * x).sin() * (k * y).cos()]);
        }
    }
    let id = |ix: usize, iy: usize| (iy * n + ix) as u32;
    let mut f = Vec::with_capacity(2 * (n - 1) * (n - 1));
    for iy in 0..n - 1 {
        for ix in 0..n - 1 {
            let (a, b, c, d) = (id(ix, iy), id(ix + 1, iy), id(ix, iy + 1), id(ix + 1, iy + 1));
            f.push([a, c, b]);
            f.push([b, c, d]);
        }
    }
    mesh(v, f)
}
