//! PLY meshes and point clouds: read ASCII, binary little endian and binary big endian; write ASCII
//! and binary little endian.
//!
//! Read: element `vertex` with `x, y, z` (any numeric type) and optional `red, green, blue`
//! (uchar, or float in `[0, 1]`); element `face` with a list property `vertex_indices` or
//! `vertex_index` (any integer types; polygons are fan-triangulated); every other element and
//! property is skipped. Written files use `float x/y/z`, `uchar red/green/blue` (when the mesh has
//! colours) and `list uchar int vertex_indices`; a point cloud has no `face` element, as trimesh
//! writes them. Errors name the file and the header line or element/field.

use std::path::Path;

use crate::error::{GeomError, Result};
use crate::mesh::TriMesh;

/// PLY encoding used when writing.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum PlyFormat {
    /// `format ascii 1.0`.
    Ascii,
    /// `format binary_little_endian 1.0`.
    BinaryLittleEndian,
}

/// Reads a PLY file (ASCII, binary little or big endian).
pub fn read(path: &Path) -> Result<TriMesh> {
    let bytes = std::fs::read(path).map_err(|e| GeomError::io(path, e))?;
    from_bytes(&bytes, path)
}

/// Writes a mesh as PLY atomically (via `behave_jobs::atomic_write`).
pub fn write(path: &Path, mesh: &TriMesh, format: PlyFormat) -> Result<()> {
    mesh.validate_named(path)?;
    behave_jobs::atomic_write(path, &to_bytes(mesh, format)).map_err(|e| match e {
        behave_jobs::JobError::Io { source, .. } => GeomError::io(path, source),
        other => GeomError::field(path, "<write>", other.to_string()),
    })
}

/// Scalar types of the PLY format.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Ty {
    I8,
    U8,
    I16,
    U16,
    I32,
    U32,
    F32,
    F64,
}

impl Ty {
    fn parse(s: &str) -> Option<Ty> {
        Some(match s {
            "char" | "int8" => Ty::I8,
            "uchar" | "uint8" => Ty::U8,
            "short" | "int16" => Ty::I16,
            "ushort" | "uint16" => Ty::U16,
            "int" | "int32" => Ty::I32,
            "uint" | "uint32" => Ty::U32,
            "float" | "float32" => Ty::F32,
            "double" | "float64" => Ty::F64,
            _ => return None,
        })
    }
    fn size(self) -> usize {
        match self {
            Ty::I8 | Ty::U8 => 1,
            Ty::I16 | Ty::U16 => 2,
            Ty::I32 | Ty::U32 | Ty::F32 => 4,
            Ty::F64 => 8,
        }
    }
    fn is_int(self) -> bool {
        !matches!(self, Ty::F32 | Ty::F64)
    }
}

#[derive(Debug, Clone)]
struct Prop {
    name: String,
    ty: Ty,
    /// `Some(count type)` for a list property.
    list: Option<Ty>,
}

#[derive(Debug, Clone)]
struct Element {
    name: String,
    count: usize,
    props: Vec<Prop>,
}

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Enc {
    Ascii,
    Le,
    Be,
}

/// Parses the header; returns the encoding, the elements and the offset of the data.
fn parse_header(bytes: &[u8], name: &Path) -> Result<(Enc, Vec<Element>, usize)> {
    let herr =
        |line: usize, msg: String| GeomError::field(name, format!("header line {line}"), msg);
    let mut pos = 0;
    let mut lineno = 0;
    let mut enc = None;
    let mut elements: Vec<Element> = Vec::new();
    loop {
        let Some(nl) = bytes[pos..].iter().position(|&b| b == b'\n') else {
            return Err(GeomError::field(
                name,
                "header",
                "no `end_header` line (truncated or not a PLY file)",
            ));
        };
        let raw = &bytes[pos..pos + nl];
        pos += nl + 1;
        lineno += 1;
        let line = std::str::from_utf8(raw).map_err(|_| herr(lineno, "not text".into()))?;
        let line = line.trim_end_matches('\r');
        let words: Vec<&str> = line.split_whitespace().collect();
        if lineno == 1 {
            if line.trim() != "ply" {
                return Err(herr(1, format!("expected `ply`, got {:?}", truncate(line))));
            }
            continue;
        }
        match words.first().copied() {
            None | Some("comment") | Some("obj_info") => {}
            Some("format") => {
                let e = match words.get(1).copied() {
                    Some("ascii") => Enc::Ascii,
                    Some("binary_little_endian") => Enc::Le,
                    Some("binary_big_endian") => Enc::Be,
                    _ => return Err(herr(lineno, format!("unknown format {:?}", truncate(line)))),
                };
                enc = Some(e);
            }
            Some("element") => {
                let (Some(en), Some(c), None) = (words.get(1), words.get(2), words.get(3)) else {
                    return Err(herr(
                        lineno,
                        format!("expected `element <name> <count>`, got {:?}", truncate(line)),
                    ));
                };
                let count = c
                    .parse::<usize>()
                    .map_err(|_| herr(lineno, format!("bad element count {c:?}")))?;
                elements.push(Element { name: en.to_string(), count, props: Vec::new() });
            }
            Some("property") => {
                let Some(el) = elements.last_mut() else {
                    return Err(herr(lineno, "property before any element".into()));
                };
                let bad = || herr(lineno, format!("bad property line {:?}", truncate(line)));
                let prop = if words.get(1) == Some(&"list") {
                    let (Some(ct), Some(it), Some(pn), None) =
                        (words.get(2), words.get(3), words.get(4), words.get(5))
                    else {
                        return Err(bad());
                    };
                    let ct = Ty::parse(ct).filter(|t| t.is_int()).ok_or_else(bad)?;
                    let it = Ty::parse(it).ok_or_else(bad)?;
                    Prop { name: pn.to_string(), ty: it, list: Some(ct) }
                } else {
                    let (Some(t), Some(pn), None) = (words.get(1), words.get(2), words.get(3))
                    else {
                        return Err(bad());
                    };
                    Prop { name: pn.to_string(), ty: Ty::parse(t).ok_or_else(bad)?, list: None }
                };
                el.props.push(prop);
            }
            Some("end_header") => break,
            Some(_) => {
                return Err(herr(
                    lineno,
                    format!("unknown header keyword in {:?}", truncate(line)),
                ));
            }
        }
    }
    let enc = enc.ok_or_else(|| GeomError::field(name, "header", "missing `format` line"))?;
    Ok((enc, elements, pos))
}

fn truncate(s: &str) -> String {
    s.chars().take(60).collect()
}

/// Sequential reader of typed values from the data section.
struct Data<'a> {
    bytes: &'a [u8],
    pos: usize,
    enc: Enc,
    /// ASCII only: end of the current element's line (each element instance is one line).
    line_end: usize,
}

impl Data<'_> {
    /// Starts the next element instance: in ASCII, the next non-blank line.
    fn begin_record(&mut self) -> std::result::Result<(), String> {
        if self.enc != Enc::Ascii {
            return Ok(());
        }
        let rest = &self.bytes[self.pos..];
        let start =
            rest.iter().position(|b| !b.is_ascii_whitespace()).ok_or("unexpected end of data")?;
        self.pos += start;
        self.line_end = self.bytes[self.pos..]
            .iter()
            .position(|&b| b == b'\n')
            .map_or(self.bytes.len(), |k| self.pos + k);
        Ok(())
    }

    /// Ends an element instance: in ASCII, nothing but whitespace may remain on its line.
    fn end_record(&mut self) -> std::result::Result<(), String> {
        if self.enc != Enc::Ascii {
            return Ok(());
        }
        let extra = self.bytes[self.pos..self.line_end]
            .split(|b| b.is_ascii_whitespace())
            .filter(|t| !t.is_empty())
            .count();
        self.pos = self.line_end;
        if extra > 0 {
            return Err(format!(
                "{extra} more values on the line than the header declares (wrong element counts?)"
            ));
        }
        Ok(())
    }

    /// Next value as f64 (exact for every PLY type), or an error message.
    fn value(&mut self, ty: Ty) -> std::result::Result<f64, String> {
        if self.enc == Enc::Ascii {
            let rest = &self.bytes[self.pos..self.line_end];
            let start = rest
                .iter()
                .position(|b| !b.is_ascii_whitespace())
                .ok_or("too few values on the line")?;
            let len = rest[start..]
                .iter()
                .position(|b| b.is_ascii_whitespace())
                .unwrap_or(rest.len() - start);
            let tok = std::str::from_utf8(&rest[start..start + len])
                .map_err(|_| "non-text data".to_string())?;
            self.pos += start + len;
            let bad = || format!("bad value {:?}", truncate(tok));
            return match ty {
                Ty::F32 => tok.parse::<f32>().map(f64::from).map_err(|_| bad()),
                Ty::F64 => tok.parse::<f64>().map_err(|_| bad()),
                _ => {
                    let v = tok.parse::<i64>().map_err(|_| bad())?;
                    let (lo, hi) = match ty {
                        Ty::I8 => (i8::MIN as i64, i8::MAX as i64),
                        Ty::U8 => (0, u8::MAX as i64),
                        Ty::I16 => (i16::MIN as i64, i16::MAX as i64),
                        Ty::U16 => (0, u16::MAX as i64),
                        Ty::I32 => (i32::MIN as i64, i32::MAX as i64),
                        _ => (0, u32::MAX as i64),
                    };
                    if v < lo || v > hi {
                        Err(format!("value {v} out of range for its type"))
                    } else {
                        Ok(v as f64)
                    }
                }
            };
        }
        let n = ty.size();
        let b = self
            .bytes
            .get(self.pos..self.pos + n)
            .ok_or("unexpected end of data (file truncated?)")?;
        self.pos += n;
        let mut a = [0u8; 8];
        a[..n].copy_from_slice(b);
        if self.enc == Enc::Be {
            a[..n].reverse();
        }
        Ok(match ty {
            Ty::I8 => a[0] as i8 as f64,
            Ty::U8 => a[0] as f64,
            Ty::I16 => i16::from_le_bytes([a[0], a[1]]) as f64,
            Ty::U16 => u16::from_le_bytes([a[0], a[1]]) as f64,
            Ty::I32 => i32::from_le_bytes([a[0], a[1], a[2], a[3]]) as f64,
            Ty::U32 => u32::from_le_bytes([a[0], a[1], a[2], a[3]]) as f64,
            Ty::F32 => f32::from_le_bytes([a[0], a[1], a[2], a[3]]) as f64,
            Ty::F64 => f64::from_le_bytes(a),
        })
    }

    /// Whether only whitespace remains.
    fn at_end(&self) -> bool {
        self.bytes[self.pos..].iter().all(|b| b.is_ascii_whitespace())
    }
}

/// Parses PLY bytes (any of the three encodings); `name` is used in errors.
pub fn from_bytes(bytes: &[u8], name: &Path) -> Result<TriMesh> {
    let (enc, elements, start) = parse_header(bytes, name)?;
    let mut data = Data { bytes, pos: start, enc, line_end: start };
    let mut vertices: Vec<[f32; 3]> = Vec::new();
    let mut colors: Vec<[u8; 3]> = Vec::new();
    let mut has_color = false;
    let mut faces: Vec<[u32; 3]> = Vec::new();
    let mut seen = (false, false);
    for el in &elements {
        let field = |i: usize, p: &str| format!("element {} {i} property {p}", el.name);
        let is_vertex = el.name == "vertex" && !seen.0;
        let is_face = el.name == "face" && !seen.1;
        // Role of each property: 0..3 = x/y/z, 3..6 = r/g/b, 6 = face index list, 7 = skip.
        let role: Vec<usize> = el
            .props
            .iter()
            .map(|p| match (is_vertex, is_face, p.name.as_str(), p.list) {
                (true, _, "x", None) => 0,
                (true, _, "y", None) => 1,
                (true, _, "z", None) => 2,
                (true, _, "red" | "diffuse_red", None) => 3,
                (true, _, "green" | "diffuse_green", None) => 4,
                (true, _, "blue" | "diffuse_blue", None) => 5,
                (_, true, "vertex_indices" | "vertex_index", Some(_)) if p.ty.is_int() => 6,
                _ => 7,
            })
            .collect();
        if is_vertex {
            seen.0 = true;
            for (k, c) in ["x", "y", "z"].iter().enumerate() {
                if !role.contains(&k) {
                    return Err(GeomError::field(
                        name,
                        format!("element vertex property {c}"),
                        "missing",
                    ));
                }
            }
            has_color = (3..6).all(|k| role.contains(&k));
        }
        if is_face {
            seen.1 = true;
            if !role.contains(&6) {
                return Err(GeomError::field(
                    name,
                    "element face property vertex_indices",
                    "missing",
                ));
            }
        }
        let cap = el.count.min(bytes.len());
        if is_vertex {
            vertices.reserve(cap);
            if has_color {
                colors.reserve(cap);
            }
        }
        let mut poly: Vec<u32> = Vec::new();
        for i in 0..el.count {
            let rec_err =
                |msg: String| GeomError::field(name, format!("element {} {i}", el.name), msg);
            data.begin_record().map_err(rec_err)?;
            let mut v = [0f32; 3];
            let mut c = [0u8; 3];
            for (p, &r) in el.props.iter().zip(&role) {
                let ferr = |msg: String| GeomError::field(name, field(i, &p.name), msg);
                if let Some(ct) = p.list {
                    let n = data.value(ct).map_err(ferr)?;
                    if n.is_nan() || n < 0.0 {
                        return Err(ferr(format!("negative list length {n}")));
                    }
                    let n = n as usize;
                    poly.clear();
                    for _ in 0..n {
                        let x = data.value(p.ty).map_err(ferr)?;
                        if r == 6 {
                            if !(x >= 0.0 && x <= u32::MAX as f64) {
                                return Err(ferr(format!("vertex index {x} out of range")));
                            }
                            poly.push(x as u32);
                        }
                    }
                    if r == 6 {
                        if poly.len() < 3 {
                            return Err(ferr(format!(
                                "a face needs at least 3 vertex indices, got {}",
                                poly.len()
                            )));
                        }
                        for k in 1..poly.len() - 1 {
                            faces.push([poly[0], poly[k], poly[k + 1]]);
                        }
                    }
                    continue;
                }
                let x = data.value(p.ty).map_err(ferr)?;
                match r {
                    0..3 => {
                        if !x.is_finite() {
                            return Err(GeomError::field(
                                name,
                                format!("vertex {i}"),
                                format!("non-finite {}", p.name),
                            ));
                        }
                        v[r] = x as f32;
                        if !v[r].is_finite() {
                            return Err(GeomError::field(
                                name,
                                format!("vertex {i}"),
                                format!("{} overflows f32", p.name),
                            ));
                        }
                    }
                    3..6 => {
                        let s = if p.ty.is_int() { x } else { x * 255.0 };
                        c[r - 3] =
                            if s.is_finite() { s.round().clamp(0.0, 255.0) as u8 } else { 0 };
                    }
                    _ => {}
                }
            }
            data.end_record().map_err(rec_err)?;
            if is_vertex {
                vertices.push(v);
                if has_color {
                    colors.push(c);
                }
            }
        }
    }
    // Only whitespace may follow the last element (some writers end binary data with a newline).
    if !data.at_end() {
        return Err(GeomError::field(
            name,
            "data",
            format!(
                "{} bytes after the last element (wrong element counts?)",
                bytes.len() - data.pos
            ),
        ));
    }
    let n = vertices.len();
    if let Some(i) = faces.iter().position(|f| f.iter().any(|&k| k as usize >= n)) {
        return Err(GeomError::field(
            name,
            "element face",
            format!(
                "triangle {i} {:?}: vertex index out of range (file has {n} vertices)",
                faces[i]
            ),
        ));
    }
    Ok(TriMesh { vertices, faces, colors: has_color.then_some(colors) })
}

/// Encodes a mesh as PLY (`float x y z`, optional `uchar red green blue`, `list uchar int
/// vertex_indices`; no face element for a point cloud). ASCII numbers use the shortest
/// representation that reads back to the same f32, so write → read is the identity.
pub fn to_bytes(mesh: &TriMesh, format: PlyFormat) -> Vec<u8> {
    let colors = mesh.colors.as_ref().filter(|c| c.len() == mesh.vertices.len());
    let mut h = String::from("ply\n");
    h += match format {
        PlyFormat::Ascii => "format ascii 1.0\n",
        PlyFormat::BinaryLittleEndian => "format binary_little_endian 1.0\n",
    };
    h += "comment behave-rs\n";
    h += &format!(
        "element vertex {}\nproperty float x\nproperty float y\nproperty float z\n",
        mesh.vertices.len()
    );
    if colors.is_some() {
        h += "property uchar red\nproperty uchar green\nproperty uchar blue\n";
    }
    if !mesh.faces.is_empty() {
        h +=
            &format!("element face {}\nproperty list uchar int vertex_indices\n", mesh.faces.len());
    }
    h += "end_header\n";
    let mut out = h.into_bytes();
    match format {
        PlyFormat::Ascii => {
            use std::fmt::Write;
            let mut s = String::new();
            for (i, v) in mesh.vertices.iter().enumerate() {
                let _ = write!(s, "{} {} {}", v[0], v[1], v[2]);
                if let Some(c) = colors {
                    let _ = write!(s, " {} {} {}", c[i][0], c[i][1], c[i][2]);
                }
                s.push('\n');
            }
            for f in &mesh.faces {
                let _ = writeln!(s, "3 {} {} {}", f[0], f[1], f[2]);
            }
            out.extend_from_slice(s.as_bytes());
        }
        PlyFormat::BinaryLittleEndian => {
            out.reserve(mesh.vertices.len() * 15 + mesh.faces.len() * 13);
            for (i, v) in mesh.vertices.iter().enumerate() {
                for x in v {
                    out.extend_from_slice(&x.to_le_bytes());
                }
                if let Some(c) = colors {
                    out.extend_from_slice(&c[i]);
                }
            }
            for f in &mesh.faces {
                out.push(3);
                for &k in f {
                    // Indices above i32::MAX cannot occur in a file this writer could hold.
                    out.extend_from_slice(&(k as i32).to_le_bytes());
                }
            }
        }
    }
    out
}
