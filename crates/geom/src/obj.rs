//! Wavefront OBJ reading: `v x y z [w]` vertices and `f` faces in the forms `i`, `i/t`, `i//n`
//! and `i/t/n`, with 1-based or negative (relative) indices; polygons are fan-triangulated.
//! Texture coordinates, normals, groups and materials are ignored. Errors name the file and line.

use std::path::Path;

use crate::error::{GeomError, Result};
use crate::mesh::TriMesh;

/// Reads an OBJ file's vertices (metres as stored) and faces.
pub fn read(path: &Path) -> Result<TriMesh> {
    let bytes = std::fs::read(path).map_err(|e| GeomError::io(path, e))?;
    let text = String::from_utf8_lossy(&bytes);
    from_str(&text, path)
}

/// Parses OBJ text; `name` is used in errors.
pub fn from_str(text: &str, name: &Path) -> Result<TriMesh> {
    let mut vertices: Vec<[f32; 3]> = Vec::new();
    let mut faces: Vec<[u32; 3]> = Vec::new();
    let mut poly: Vec<u32> = Vec::new();
    // Backslash at the end of a line continues it (part of the OBJ spec).
    let mut joined = String::new();
    let mut start_line = 0;
    for (i, raw) in text.lines().enumerate() {
        if joined.is_empty() {
            start_line = i + 1;
        }
        let raw = raw.split('#').next().unwrap_or("");
        if let Some(body) = raw.trim_end().strip_suffix('\\') {
            joined.push_str(body);
            joined.push(' ');
            continue;
        }
        joined.push_str(raw);
        let line = std::mem::take(&mut joined);
        let lerr = |msg: String| GeomError::field(name, format!("line {start_line}"), msg);
        let mut words = line.split_whitespace();
        match words.next() {
            Some("v") => {
                let mut c = [0f32; 3];
                for (k, ck) in c.iter_mut().enumerate() {
                    let w = words
                        .next()
                        .ok_or_else(|| lerr(format!("vertex needs 3 coordinates, got {k}")))?;
                    let x: f32 = w.parse().map_err(|_| lerr(format!("bad coordinate {w:?}")))?;
                    if !x.is_finite() {
                        return Err(lerr(format!(
                            "non-finite coordinate {w:?} (vertex {})",
                            vertices.len()
                        )));
                    }
                    *ck = x;
                }
                vertices.push(c);
            }
            Some("f") => {
                poly.clear();
                for w in words {
                    let idx = w.split('/').next().unwrap_or("");
                    let k: i64 = idx.parse().map_err(|_| lerr(format!("bad face index {w:?}")))?;
                    let n = vertices.len() as i64;
                    let abs = if k > 0 { k - 1 } else { n + k };
                    if k == 0 || abs < 0 || abs >= n {
                        return Err(lerr(format!(
                            "face index {k} out of range ({n} vertices so far)"
                        )));
                    }
                    poly.push(abs as u32);
                }
                if poly.len() < 3 {
                    return Err(lerr(format!(
                        "a face needs at least 3 vertices, got {}",
                        poly.len()
                    )));
                }
                for k in 1..poly.len() - 1 {
                    faces.push([poly[0], poly[k], poly[k + 1]]);
                }
            }
            _ => {}
        }
    }
    Ok(TriMesh::new(vertices, faces))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn parse(s: &str) -> Result<TriMesh> {
        from_str(s, Path::new("m.obj"))
    }

    #[test]
    fn forms_negative_indices_and_fans() {
        let m = parse(
            "# cube corner\nv 0 0 0\nv 1 0 0\nv 1 1 0 1.0\nv 0 1 0\nvt 0 0\nvn 0 0 1\n\
             f 1/1/1 2/1/1 3/1/1 4/1/1\nf -4//1 -3//1 -1//1\nf 1/1 \\\n 2/1 4/1\ng x\nusemtl m\n",
        )
        .unwrap();
        assert_eq!(m.vertices.len(), 4);
        assert_eq!(m.vertices[2], [1.0, 1.0, 0.0]);
        assert_eq!(m.faces, vec![[0, 1, 2], [0, 2, 3], [0, 1, 3], [0, 1, 3]]);
    }

    #[test]
    fn errors_carry_line_numbers() {
        let cases = [
            ("v 0 0 0\nv 1 0\n", "line 2"),
            ("v 0 0 0\nv 1 0 x\n", "line 2"),
            ("v 0 0 0\nv 1 0 0\nv 0 1 0\n\nf 1 2 4\n", "line 5"),
            ("v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 0\n", "line 4"),
            ("v 0 0 0\nv 1 0 0\nv 0 1 0\nf -4 1 2\n", "line 4"),
            ("v 0 0 0\nv 1 0 0\nf 1 2\n", "line 3"),
            ("v 0 0 nan\n", "line 1"),
            ("v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 a 2\n", "line 4"),
        ];
        for (text, line) in cases {
            match parse(text) {
                Err(GeomError::Field { field, path, .. }) => {
                    assert_eq!(field, line, "{text:?}");
                    assert_eq!(path, Path::new("m.obj"));
                }
                other => panic!("{text:?}: expected error, got {other:?}"),
            }
        }
    }
}
