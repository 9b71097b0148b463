//! The 20 BEHAVE objects as procedural meshes, with BEHAVE's template file names.
//!
//! Each object is a union of closed primitives (boxes, cylinders, spheres, tori, tubes, cups;
//! see [`prims`]) with a part id per face for colouring. Two meshes are built from the same
//! recipe at different edge lengths: the *simplified template* (`<obj>_f1000.ply` and friends:
//! about 1000 faces, as BEHAVE's `_fXXXX` suffix counts the faces of its decimated scans; 2500
//! for the chairs, 2000 for `tablesquare`) whose mean BEHAVE uses to centre the fits, and a
//! denser *full mesh* (`<obj>.obj`, about 4× the faces).
//! Frame: see [`catalog`] (y down, standing on `y = 0`).
//!
//! Dimensions (metres, width x × height y × depth z of the main parts; chosen from typical
//! retail products of each kind, as BEHAVE's scans are not available here):
//!
//! | object | main dimensions | structure |
//! |---|---|---|
//! | backpack | 0.30 × 0.42 × 0.16 body | front pocket, two shoulder straps (+z side), top loop handle |
//! | basketball | Ø 0.24 | sphere with an equator seam |
//! | boxlarge | 0.60 × 0.42 × 0.40 | cardboard box, tape strip on top |
//! | boxlong | 0.80 × 0.22 × 0.22 | idem |
//! | boxmedium | 0.42 × 0.30 × 0.32 | idem |
//! | boxsmall | 0.30 × 0.22 × 0.24 | idem |
//! | boxtiny | 0.20 × 0.12 × 0.16 | idem |
//! | chairblack | seat 0.46 × 0.46 at 0.47 m, total height 0.94 m | four round legs, two posts, backrest 0.44 × 0.40 |
//! | chairwood | seat 0.42 × 0.40 at 0.45 m, total height 0.88 m | four square legs (rear ones up to the top), three back slats |
//! | keyboard | 0.44 × 0.035 × 0.14 | base and five key rows |
//! | monitor | screen 0.54 × 0.33 × 0.045, top at 0.45 m | round base Ø 0.20, neck, display panel |
//! | plasticcontainer | 0.54 × 0.28 × 0.38 body, lid 0.57 × 0.41 | side handles |
//! | stool | seat Ø 0.34 at 0.46 m | four splayed legs, foot ring |
//! | suitcase | 0.42 × 0.62 × 0.24 shell, 0.69 m with handle | top handle, four wheels |
//! | tablesmall | top 0.60 × 0.45 at 0.50 m | four square legs |
//! | tablesquare | top 0.75 × 0.75 at 0.74 m | four round legs |
//! | toolbox | 0.42 × 0.205 × 0.22, 0.27 m with handle | lid, carry handle |
//! | trashbin | Ø 0.30 × 0.36, wall 8 mm | open cup with a rolled rim |
//! | yogaball | Ø 0.65 | sphere |
//! | yogamat | rolled: Ø 0.15 × 0.61, core Ø 0.05 | tube with two straps |

pub mod catalog;
pub mod prims;

use crate::error::{Result, SynthError};
use behave_geom::TriMesh;

/// The 20 BEHAVE object names (the data crate's list, reference `behave_format.md` §1.2).
pub use behave_data::layout::OBJECT_NAMES;

/// A mesh with one part id per face.
#[derive(Debug, Clone, PartialEq)]
pub struct PartMesh {
    /// The triangle mesh (object frame, metres).
    pub mesh: TriMesh,
    /// Part id of each face, an index into [`ObjectModel::parts`].
    pub face_parts: Vec<u8>,
    /// Face ranges of the closed components the mesh is the union of.
    pub components: Vec<(usize, usize)>,
}

/// One procedural object: simplified template, full mesh, parts.
#[derive(Debug, Clone, PartialEq)]
pub struct ObjectModel {
    /// BEHAVE object name, e.g. `chairwood`.
    pub name: String,
    /// Simplified template (the mesh BEHAVE's fits are expressed in).
    pub simplified: PartMesh,
    /// Denser mesh written as `<obj>.obj`.
    pub full: PartMesh,
    /// Part names and RGB colours.
    pub parts: Vec<catalog::Part>,
}

/// Target face count of the simplified template, the `_fXXXX` of its file name.
pub fn simplified_target(name: &str) -> usize {
    match name {
        "chairblack" | "chairwood" => 2500,
        "tablesquare" => 2000,
        _ => 1000,
    }
}

/// BEHAVE's file name of the simplified template (reference §3.2), e.g. `monitor_closed_f1000.ply`.
pub fn simplified_file_name(name: &str) -> String {
    match name {
        "chairblack" | "chairwood" => format!("{name}_f2500.ply"),
        "tablesquare" => "tablesquare_f2000.ply".to_string(),
        "monitor" => "monitor_closed_f1000.ply".to_string(),
        _ => format!("{name}_f1000.ply"),
    }
}

/// Checks that `name` is one of the 20 objects.
pub fn check_name(name: &str) -> Result<()> {
    if OBJECT_NAMES.contains(&name) {
        Ok(())
    } else {
        Err(SynthError::Arg(format!("unknown object `{name}`; known: {}", OBJECT_NAMES.join(", "))))
    }
}

fn to_part_mesh(b: prims::PartBuilder) -> PartMesh {
    let vertices = b.vertices.iter().map(|v| [v[0] as f32, v[1] as f32, v[2] as f32]).collect();
    PartMesh {
        mesh: TriMesh { vertices, faces: b.faces, colors: None },
        face_parts: b.parts,
        components: b.components,
    }
}

/// Builds object `name` with about `target` faces by bisecting the edge length (log scale).
fn build_with_target(name: &str, target: usize) -> Result<PartMesh> {
    let mut best: Option<(usize, prims::PartBuilder)> = None;
    let (mut lo, mut hi) = (0.002f64.ln(), 0.2f64.ln());
    for _ in 0..24 {
        let mid = 0.5 * (lo + hi);
        let (b, _) = catalog::build(name, mid.exp())
            .ok_or_else(|| SynthError::Arg(format!("unknown object `{name}`")))?;
        let n = b.faces.len();
        let err = n.abs_diff(target);
        if best.as_ref().is_none_or(|(e, _)| err < *e) {
            best = Some((err, b));
        }
        if n > target {
            lo = mid;
        } else {
            hi = mid;
        }
    }
    best.map(|(_, b)| to_part_mesh(b))
        .ok_or_else(|| SynthError::Arg(format!("cannot build object `{name}`")))
}

/// Builds object `name` (simplified template and full mesh). Deterministic.
pub fn build(name: &str) -> Result<ObjectModel> {
    check_name(name)?;
    let target = simplified_target(name);
    let simplified = build_with_target(name, target)?;
    let full = build_with_target(name, 4 * target)?;
    let parts = catalog::build(name, 0.05).map(|(_, p)| p).unwrap_or_default();
    Ok(ObjectModel { name: name.to_string(), simplified, full, parts })
}

/// The mean of the simplified template's vertices: BEHAVE's fit centre `c` (reference §3.2).
pub fn template_centre(m: &ObjectModel) -> [f64; 3] {
    let v = &m.simplified.mesh.vertices;
    let mut c = [0.0f64; 3];
    for p in v {
        for k in 0..3 {
            c[k] += p[k] as f64;
        }
    }
    c.map(|x| x / v.len().max(1) as f64)
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::collections::HashMap;

    fn closed(faces: &[[u32; 3]]) -> bool {
        let mut seen: HashMap<(u32, u32), u32> = HashMap::new();
        for f in faces {
            for k in 0..3 {
                *seen.entry((f[k], f[(k + 1) % 3])).or_default() += 1;
            }
        }
        seen.iter().all(|(&(a, b), &n)| n == 1 && seen.get(&(b, a)) == Some(&1))
    }

    fn extent(name: &str, m: &TriMesh) -> [f32; 3] {
        let mut lo = [f32::MAX; 3];
        let mut hi = [f32::MIN; 3];
        for v in &m.vertices {
            for k in 0..3 {
                lo[k] = lo[k].min(v[k]);
                hi[k] = hi[k].max(v[k]);
            }
        }
        assert!(
            hi[1].abs() < 2e-3,
            "{name} must stand on y = 0 (within 2 mm: polygonal tubes), lowest point {}",
            hi[1]
        );
        [0, 1, 2].map(|k| hi[k] - lo[k])
    }

    #[test]
    fn all_objects_build_closed_with_target_counts_and_sizes() {
        // Expected overall extents (x, height, z) in metres, from the recipes' dimensions table.
        let expect: [(&str, [f32; 3]); 6] = [
            ("basketball", [0.24, 0.24, 0.24]),
            ("boxlarge", [0.60, 0.424, 0.40]),
            ("yogaball", [0.65, 0.65, 0.65]),
            ("tablesquare", [0.70, 0.74, 0.70]),
            ("yogamat", [0.61, 0.15, 0.15]),
            ("chairblack", [0.46, 0.94, 0.46]),
        ];
        for name in OBJECT_NAMES {
            let m = build(name).unwrap();
            let t = simplified_target(name);
            let n = m.simplified.mesh.faces.len();
            assert!(n.abs_diff(t) * 100 <= t * 10, "{name}: {n} faces, target {t}");
            assert!(m.full.mesh.faces.len() > 2 * n, "{name}: full mesh not denser");
            assert_eq!(m.simplified.face_parts.len(), m.simplified.mesh.faces.len());
            assert!(m.simplified.face_parts.iter().all(|&p| (p as usize) < m.parts.len()));
            for pm in [&m.simplified, &m.full] {
                for &(a, b) in &pm.components {
                    assert!(closed(&pm.mesh.faces[a..b]), "{name}: component not closed");
                }
            }
            let e = extent(name, &m.simplified.mesh);
            if let Some((_, want)) = expect.iter().find(|(n, _)| *n == name) {
                for k in 0..3 {
                    assert!((e[k] - want[k]).abs() < 0.06, "{name}: extent {e:?} vs {want:?}");
                }
            }
            assert!(e.iter().all(|&x| x > 0.03 && x < 1.0), "{name}: extent {e:?}");
        }
    }

    #[test]
    fn build_is_deterministic_and_names_checked() {
        assert_eq!(build("chairwood").unwrap(), build("chairwood").unwrap());
        assert!(build("sofa").is_err());
        assert_eq!(simplified_file_name("monitor"), "monitor_closed_f1000.ply");
        assert_eq!(simplified_file_name("chairblack"), "chairblack_f2500.ply");
        assert_eq!(simplified_file_name("toolbox"), "toolbox_f1000.ply");
    }
}
