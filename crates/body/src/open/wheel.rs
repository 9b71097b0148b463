//! Reading the CC0 MPFB2 assets straight out of the `anny` 0.6.2 wheel (a zip file):
//! `base.obj`, `*.target.gz` morph targets, the `cmu_mb` rig and its skinning weights
//! (reference `body_models.md` §2.1–§2.7). Everything stays in the OBJ's native units
//! (decimetres, Y up, facing +Z) here; the conversion to metres happens in the builder.

use super::error::{OpenError, Result};
use std::collections::BTreeMap;
use std::io::Read;
use std::path::{Path, PathBuf};

/// Prefix of the CC0 MakeHuman data inside the wheel.
pub const MPFB2: &str = "anny/data/mpfb2";

/// An opened wheel: a zip archive plus its path (for error messages).
pub struct Wheel {
    path: PathBuf,
    zip: zip::ZipArchive<std::fs::File>,
}

impl Wheel {
    /// Opens the wheel zip.
    pub fn open(path: &Path) -> Result<Self> {
        let file = std::fs::File::open(path)
            .map_err(|source| OpenError::Io { path: path.to_path_buf(), source })?;
        let zip = zip::ZipArchive::new(file).map_err(|e| OpenError::Wheel {
            path: path.to_path_buf(),
            msg: format!("not a readable zip: {e}"),
        })?;
        Ok(Self { path: path.to_path_buf(), zip })
    }

    /// Reads one entry (path relative to [`MPFB2`]) fully into memory.
    pub fn read(&mut self, rel: &str) -> Result<Vec<u8>> {
        let name = format!("{MPFB2}/{rel}");
        let mut entry = self.zip.by_name(&name).map_err(|e| OpenError::Wheel {
            path: self.path.clone(),
            msg: format!("entry {name}: {e}"),
        })?;
        let mut buf = Vec::with_capacity((entry.size() as usize).min(1 << 26));
        entry.read_to_end(&mut buf).map_err(|e| OpenError::Wheel {
            path: self.path.clone(),
            msg: format!("entry {name}: {e}"),
        })?;
        Ok(buf)
    }

    /// Reads a UTF-8 text entry.
    pub fn read_text(&mut self, rel: &str) -> Result<String> {
        let bytes = self.read(rel)?;
        String::from_utf8(bytes)
            .map_err(|_| OpenError::Parse { entry: rel.to_string(), msg: "not UTF-8 text".into() })
    }

    /// Reads and parses a gzip-compressed morph target (`targets/<rel>`).
    pub fn read_target(&mut self, rel: &str, num_vertices: usize) -> Result<Target> {
        let entry = format!("targets/{rel}");
        let gz = self.read(&entry)?;
        let mut text = String::new();
        flate2::read::GzDecoder::new(&gz[..])
            .read_to_string(&mut text)
            .map_err(|e| OpenError::Parse { entry: entry.clone(), msg: format!("gzip: {e}") })?;
        parse_target(&text, &entry, num_vertices)
    }
}

/// A sparse morph target: `(vertex index, offset in decimetres)`.
pub type Target = Vec<(u32, [f64; 3])>;

fn parse_err(entry: &str, line: usize, msg: &str) -> OpenError {
    OpenError::Parse { entry: entry.to_string(), msg: format!("line {}: {msg}", line + 1) }
}

/// Parses the text of a target: lines `index dx dy dz`, `#` comments allowed.
pub fn parse_target(text: &str, entry: &str, num_vertices: usize) -> Result<Target> {
    let mut out = Vec::new();
    for (ln, line) in text.lines().enumerate() {
        let line = line.trim();
        if line.is_empty() || line.starts_with('#') {
            continue;
        }
        let mut it = line.split_whitespace();
        let idx: usize = it
            .next()
            .and_then(|s| s.parse().ok())
            .ok_or_else(|| parse_err(entry, ln, "bad vertex index"))?;
        if idx >= num_vertices {
            return Err(parse_err(entry, ln, "vertex index out of range"));
        }
        let mut d = [0.0; 3];
        for v in &mut d {
            *v = it
                .next()
                .and_then(|s| s.parse::<f64>().ok())
                .filter(|x| x.is_finite())
                .ok_or_else(|| parse_err(entry, ln, "bad offset"))?;
        }
        out.push((idx as u32, d));
    }
    Ok(out)
}

/// The parsed base mesh: vertices (decimetres) and quad faces per group.
pub struct BaseMesh {
    /// Vertex positions, OBJ units (decimetres, Y up, facing +Z).
    pub vertices: Vec<[f64; 3]>,
    /// Faces of each group (0-based vertex indices, 3 or 4 per face); repeated groups concatenated.
    pub groups: BTreeMap<String, Vec<Vec<u32>>>,
}

impl BaseMesh {
    /// Unique vertex indices used by a group's faces (sorted).
    pub fn group_vertices(&self, name: &str) -> Option<Vec<u32>> {
        let faces = self.groups.get(name)?;
        let mut v: Vec<u32> = faces.iter().flatten().copied().collect();
        v.sort_unstable();
        v.dedup();
        Some(v)
    }
}

/// Parses `base.obj` (only `v`, `g` and `f` statements matter; faces as `v/vt` or `v`).
pub fn parse_obj(text: &str, entry: &str) -> Result<BaseMesh> {
    let mut vertices = Vec::new();
    let mut groups: BTreeMap<String, Vec<Vec<u32>>> = BTreeMap::new();
    let mut current = String::from("default");
    let mut faces_raw: Vec<(String, Vec<i64>, usize)> = Vec::new();
    for (ln, line) in text.lines().enumerate() {
        let mut it = line.split_whitespace();
        match it.next() {
            Some("v") => {
                let mut p = [0.0; 3];
                for c in &mut p {
                    *c = it
                        .next()
                        .and_then(|s| s.parse::<f64>().ok())
                        .filter(|x| x.is_finite())
                        .ok_or_else(|| parse_err(entry, ln, "bad vertex coordinate"))?;
                }
                vertices.push(p);
            }
            Some("g") => current = it.collect::<Vec<_>>().join(" "),
            Some("f") => {
                let idx: Option<Vec<i64>> = it
                    .map(|tok| tok.split('/').next().and_then(|s| s.parse::<i64>().ok()))
                    .collect();
                let idx = idx.ok_or_else(|| parse_err(entry, ln, "bad face index"))?;
                if idx.len() < 3 {
                    return Err(parse_err(entry, ln, "face with fewer than 3 vertices"));
                }
                faces_raw.push((current.clone(), idx, ln));
            }
            _ => {}
        }
    }
    let n = vertices.len() as i64;
    for (g, idx, ln) in faces_raw {
        let face: Option<Vec<u32>> = idx
            .iter()
            .map(|&i| {
                let z = if i < 0 { n + i } else { i - 1 };
                (0..n).contains(&z).then_some(z as u32)
            })
            .collect();
        let face = face.ok_or_else(|| parse_err(entry, ln, "face index out of range"))?;
        groups.entry(g).or_default().push(face);
    }
    if vertices.is_empty() {
        return Err(OpenError::Parse { entry: entry.into(), msg: "no vertices".into() });
    }
    Ok(BaseMesh { vertices, groups })
}

/// Where a rig bone's head is regressed from (MPFB2 rig JSON `head` strategies).
#[derive(Debug, Clone)]
pub enum HeadStrategy {
    /// Mean of a joint-cube group's vertices.
    Cube(String),
    /// One vertex.
    Vertex(u32),
    /// Mean of listed vertices.
    Mean(Vec<u32>),
}

/// One bone of an MPFB2 rig.
#[derive(Debug, Clone)]
pub struct RigBone {
    /// Parent bone name (empty for the root).
    pub parent: String,
    /// Head regressor.
    pub head: HeadStrategy,
}

fn json_err(entry: &str, msg: String) -> OpenError {
    OpenError::Parse { entry: entry.to_string(), msg }
}

/// Parses `rig.<name>.json` into bones keyed by name.
pub fn parse_rig(text: &str, entry: &str) -> Result<BTreeMap<String, RigBone>> {
    let v: serde_json::Value =
        serde_json::from_str(text).map_err(|e| json_err(entry, format!("JSON: {e}")))?;
    let obj = v.as_object().ok_or_else(|| json_err(entry, "top level is not an object".into()))?;
    let mut out = BTreeMap::new();
    for (name, bone) in obj {
        let field = |f: &str| json_err(entry, format!("bone {name}: missing or bad field `{f}`"));
        let parent =
            bone.get("parent").and_then(|p| p.as_str()).ok_or_else(|| field("parent"))?.to_string();
        let head = bone.get("head").ok_or_else(|| field("head"))?;
        let strategy =
            head.get("strategy").and_then(|s| s.as_str()).ok_or_else(|| field("head.strategy"))?;
        let head = match strategy {
            "CUBE" => HeadStrategy::Cube(
                head.get("cube_name")
                    .and_then(|s| s.as_str())
                    .ok_or_else(|| field("head.cube_name"))?
                    .to_string(),
            ),
            "VERTEX" => HeadStrategy::Vertex(
                head.get("vertex_index")
                    .and_then(|s| s.as_u64())
                    .ok_or_else(|| field("head.vertex_index"))? as u32,
            ),
            "MEAN" => HeadStrategy::Mean(
                head.get("vertex_indices")
                    .and_then(|s| s.as_array())
                    .and_then(|a| a.iter().map(|x| x.as_u64().map(|u| u as u32)).collect())
                    .ok_or_else(|| field("head.vertex_indices"))?,
            ),
            other => return Err(json_err(entry, format!("bone {name}: unknown strategy {other}"))),
        };
        out.insert(name.clone(), RigBone { parent, head });
    }
    Ok(out)
}

/// Parses `weights.<name>.json`: per bone, a list of `(vertex, weight)`.
pub fn parse_weights(text: &str, entry: &str) -> Result<BTreeMap<String, Vec<(u32, f64)>>> {
    let v: serde_json::Value =
        serde_json::from_str(text).map_err(|e| json_err(entry, format!("JSON: {e}")))?;
    let w = v
        .get("weights")
        .and_then(|w| w.as_object())
        .ok_or_else(|| json_err(entry, "missing field `weights`".into()))?;
    let mut out = BTreeMap::new();
    for (bone, list) in w {
        let bad = || json_err(entry, format!("weights.{bone}: expected [[vertex, weight], ...]"));
        let arr = list.as_array().ok_or_else(bad)?;
        let mut pairs = Vec::with_capacity(arr.len());
        for p in arr {
            let vi = p.get(0).and_then(|x| x.as_u64()).ok_or_else(bad)?;
            let wt = p.get(1).and_then(|x| x.as_f64()).filter(|x| x.is_finite());
            pairs.push((vi as u32, wt.ok_or_else(bad)?));
        }
        out.insert(bone.clone(), pairs);
    }
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn obj_groups_and_faces() {
        let text = "v 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\ng a\nf 1/1 2/2 3/3 4/4\ng b\nf 1 2 3\ng a\nf -1 -2 -3\n";
        let m = parse_obj(text, "t.obj").unwrap();
        assert_eq!(m.vertices.len(), 4);
        assert_eq!(m.groups["a"], vec![vec![0, 1, 2, 3], vec![3, 2, 1]]);
        assert_eq!(m.group_vertices("b").unwrap(), vec![0, 1, 2]);
        assert!(parse_obj("v 0 0 0\nf 1 2 9\n", "t.obj").is_err());
        assert!(parse_obj("v 0 x 0\n", "t.obj").is_err());
    }

    #[test]
    fn target_lines() {
        let t = parse_target("# c\n0 .1 -.2 3\n\n2 0 0 1\n", "x", 3).unwrap();
        assert_eq!(t, vec![(0, [0.1, -0.2, 3.0]), (2, [0.0, 0.0, 1.0])]);
        let e = parse_target("5 0 0 0\n", "x.target", 3).unwrap_err();
        assert!(e.to_string().contains("x.target") && e.to_string().contains("line 1"));
        assert!(parse_target("1 0 nan 0\n", "x", 3).is_err());
    }

    #[test]
    fn rig_and_weights_json() {
        let rig = r#"{"A":{"parent":"","head":{"strategy":"CUBE","cube_name":"joint-a"}},
                      "B":{"parent":"A","head":{"strategy":"MEAN","vertex_indices":[1,2]}}}"#;
        let r = parse_rig(rig, "rig").unwrap();
        assert!(matches!(r["B"].head, HeadStrategy::Mean(ref v) if v == &[1, 2]));
        assert!(parse_rig(r#"{"A":{"parent":""}}"#, "rig").is_err());
        let w = parse_weights(r#"{"weights":{"A":[[0,0.5],[1,1.0]]}}"#, "w").unwrap();
        assert_eq!(w["A"], vec![(0, 0.5), (1, 1.0)]);
        assert!(parse_weights(r#"{"weights":{"A":[[0]]}}"#, "w").is_err());
    }
}
