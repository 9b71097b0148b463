//! The default Anny topology rebuilt from `base.obj` (reference `body_models.md` §2.3): the `body`
//! group (optionally with the eye and tongue helper groups), the "nudity edit", removal of
//! unattached vertices and shorter-diagonal triangulation. With the eyes and tongue included
//! (the default) the result is closed: every edge is shared by exactly two triangles (checked by
//! the builder with [`edge_stats`] and reported).

use super::error::{OpenError, Result};
use super::wheel::BaseMesh;
use std::collections::HashMap;

/// Vertices whose faces the nudity edit drops (left and right ranges, inclusive).
const NUDITY_DROP: [(u32, u32); 2] = [(1778, 1793), (8450, 8465)];

/// Cap quads the nudity edit adds (base-mesh indices, Anny's `get_edited_mesh_faces`).
const NUDITY_CAPS: [[u32; 4]; 14] = [
    [8437, 8438, 8439, 8440],
    [8436, 8437, 8440, 8441],
    [8435, 8436, 8441, 8442],
    [8434, 8435, 8442, 8443],
    [8449, 8434, 8443, 8444],
    [8448, 8449, 8444, 8445],
    [8447, 8448, 8445, 8446],
    [1762, 1771, 1770, 1763],
    [1763, 1770, 1769, 1764],
    [1764, 1769, 1768, 1765],
    [1765, 1768, 1767, 1766],
    [1762, 1777, 1772, 1771],
    [1777, 1776, 1773, 1772],
    [1776, 1775, 1774, 1773],
];

/// Which helper groups go into the mesh besides `body`.
#[derive(Debug, Clone, Copy)]
pub struct TopologyOptions {
    /// Include `helper-l-eye` / `helper-r-eye`.
    pub eyes: bool,
    /// Include `helper-tongue`.
    pub tongue: bool,
}

/// The resulting triangle mesh topology over the base mesh.
#[derive(Debug, Clone)]
pub struct Topology {
    /// Base-mesh index of each kept vertex, ascending.
    pub base_index: Vec<u32>,
    /// Triangles over the kept vertices.
    pub triangles: Vec<[u32; 3]>,
    /// Number of quads before triangulation.
    pub num_quads: usize,
}

impl Topology {
    /// Number of mesh vertices.
    pub fn num_vertices(&self) -> usize {
        self.base_index.len()
    }

    /// Positions of the mesh vertices picked from positions of all base-mesh vertices.
    pub fn positions(&self, base: &[[f64; 3]]) -> Vec<[f64; 3]> {
        self.base_index.iter().map(|&i| base[i as usize]).collect()
    }
}

fn group<'a>(mesh: &'a BaseMesh, name: &str) -> Result<&'a Vec<Vec<u32>>> {
    mesh.groups.get(name).ok_or_else(|| OpenError::Parse {
        entry: "3dobjs/base.obj".into(),
        msg: format!("missing group `{name}`"),
    })
}

fn dist2(a: [f64; 3], b: [f64; 3]) -> f64 {
    (0..3).map(|i| (a[i] - b[i]).powi(2)).sum()
}

/// Builds the topology from the base mesh.
pub fn build(mesh: &BaseMesh, opts: TopologyOptions) -> Result<Topology> {
    let mut quads: Vec<Vec<u32>> = group(mesh, "body")?.clone();
    if opts.eyes {
        quads.extend(group(mesh, "helper-l-eye")?.iter().cloned());
        quads.extend(group(mesh, "helper-r-eye")?.iter().cloned());
    }
    if opts.tongue {
        quads.extend(group(mesh, "helper-tongue")?.iter().cloned());
    }
    let dropped = |v: u32| NUDITY_DROP.iter().any(|&(a, b)| (a..=b).contains(&v));
    quads.retain(|f| !f.iter().any(|&v| dropped(v)));
    quads.extend(NUDITY_CAPS.iter().map(|q| q.to_vec()));
    if quads.iter().any(|f| f.len() != 4) {
        return Err(OpenError::Build("default topology expects quads only".into()));
    }
    let nv = mesh.vertices.len();
    let mut used = vec![false; nv];
    for &v in quads.iter().flatten() {
        if v as usize >= nv {
            return Err(OpenError::Build(format!("face vertex {v} out of range")));
        }
        used[v as usize] = true;
    }
    let base_index: Vec<u32> = (0..nv as u32).filter(|&i| used[i as usize]).collect();
    let mut remap = vec![u32::MAX; nv];
    for (new, &old) in base_index.iter().enumerate() {
        remap[old as usize] = new as u32;
    }
    let p = &mesh.vertices;
    let mut triangles = Vec::with_capacity(quads.len() * 2);
    for q in &quads {
        let [a, b, c, d] = [q[0], q[1], q[2], q[3]];
        let ac = dist2(p[a as usize], p[c as usize]);
        let bd = dist2(p[b as usize], p[d as usize]);
        let r = |v: u32| remap[v as usize];
        if ac <= bd {
            triangles.push([r(a), r(b), r(c)]);
            triangles.push([r(c), r(d), r(a)]);
        } else {
            triangles.push([r(a), r(b), r(d)]);
            triangles.push([r(d), r(b), r(c)]);
        }
    }
    Ok(Topology { base_index, triangles, num_quads: quads.len() })
}

/// Boundary loops: chains of directed edges that only one triangle uses, each loop listed in
/// its faces' traversal order. Errors if the boundary is not a union of simple loops.
pub fn boundary_loops(tris: &[[u32; 3]]) -> Result<Vec<Vec<u32>>> {
    let mut count: HashMap<(u32, u32), usize> = HashMap::new();
    for t in tris {
        for k in 0..3 {
            let (a, b) = (t[k], t[(k + 1) % 3]);
            *count.entry((a.min(b), a.max(b))).or_default() += 1;
        }
    }
    let mut next: HashMap<u32, u32> = HashMap::new();
    for t in tris {
        for k in 0..3 {
            let (a, b) = (t[k], t[(k + 1) % 3]);
            if count[&(a.min(b), a.max(b))] == 1 && next.insert(a, b).is_some() {
                return Err(OpenError::Build(format!("boundary vertex {a} is non-manifold")));
            }
        }
    }
    let mut starts: Vec<u32> = next.keys().copied().collect();
    starts.sort_unstable();
    let mut seen = std::collections::HashSet::new();
    let mut loops = Vec::new();
    for s in starts {
        if seen.contains(&s) {
            continue;
        }
        let mut l = vec![s];
        seen.insert(s);
        let mut v = s;
        loop {
            let n = *next
                .get(&v)
                .ok_or_else(|| OpenError::Build(format!("open boundary chain at vertex {v}")))?;
            if n == s {
                break;
            }
            if !seen.insert(n) {
                return Err(OpenError::Build(format!("boundary loop revisits vertex {n}")));
            }
            l.push(n);
            v = n;
        }
        loops.push(l);
    }
    Ok(loops)
}

/// Counts of edges used by 1 (boundary), 2 (manifold) and more than 2 triangles.
pub fn edge_stats(tris: &[[u32; 3]]) -> (usize, usize, usize) {
    let mut count: HashMap<(u32, u32), usize> = HashMap::new();
    for t in tris {
        for k in 0..3 {
            let (a, b) = (t[k], t[(k + 1) % 3]);
            *count.entry((a.min(b), a.max(b))).or_default() += 1;
        }
    }
    let mut s = (0, 0, 0);
    for &c in count.values() {
        match c {
            1 => s.0 += 1,
            2 => s.1 += 1,
            _ => s.2 += 1,
        }
    }
    s
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn capping_a_square_tube_closes_it() {
        // An open box without top and bottom: 4 quads as 8 triangles → two boundary loops.
        let mut tris = Vec::new();
        for k in 0..4u32 {
            let (a, b) = (k, (k + 1) % 4);
            tris.push([a, b, b + 4]);
            tris.push([b + 4, a + 4, a]);
        }
        let loops = boundary_loops(&tris).unwrap();
        assert_eq!(loops.len(), 2);
        assert!(loops.iter().all(|l| l.len() == 4));
        assert_eq!(edge_stats(&tris).0, 8);
        for (next, l) in (8..).zip(loops) {
            for k in 0..l.len() {
                tris.push([l[(k + 1) % l.len()], l[k], next]);
            }
        }
        assert_eq!(edge_stats(&tris), (0, 24, 0));
        assert!(boundary_loops(&tris).unwrap().is_empty());
    }
}
