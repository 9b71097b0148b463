//! The compact binary asset of one open-body variant.
//!
//! Layout: magic `BHVOPEN\0` (8 bytes), `u32` version, `u32` uncompressed payload length, then
//! the zlib-compressed payload, all little-endian:
//! `u32 V, F, J, K`; `name` and `metadata` (JSON) as `u32` length + UTF-8;
//! `f32 v_template[V·3]`; `f32 scale[K]`; shape directions quantised as `i16 q` with
//! `dir = q · scale[k]`, stored component-major (`[k][v][c]`) as a low-byte plane then a
//! high-byte plane (better compression); `u16 faces[F·3]`; weights as `u8 count[V]`,
//! `u8 joint[N]`, `f32 weight[N]`; regressor as `u16 count[J]`, `u16 vertex[M]`, `f32 w[M]`;
//! `f32 j_template[J·3]`; `f32 j_shapedirs[J·3·K]` (layout `[(j·3 + c)·K + k]`);
//! `u8 parts[V]`; `u8` keypoint count then per keypoint a tag (0 missing, 1 joint + `u16`,
//! 2 vertices + `u16` count + `(u16, f32)` pairs).

use super::error::{OpenError, Result};
use crate::KeypointSource;
use std::io::{Read, Write};

/// File magic.
pub const MAGIC: &[u8; 8] = b"BHVOPEN\0";
/// Format version.
pub const VERSION: u32 = 1;

/// One decoded (or to-be-encoded) variant, in its stored precision.
#[derive(Debug, Clone, PartialEq)]
pub struct OpenAsset {
    /// `open-male`, `open-female` or `open-neutral`.
    pub name: String,
    /// JSON metadata (source, licence, PCA errors, sampling).
    pub metadata: String,
    /// T-posed mean-shape vertices, metres.
    pub v_template: Vec<[f32; 3]>,
    /// Triangles.
    pub faces: Vec<[u16; 3]>,
    /// Number of betas `K`.
    pub num_betas: usize,
    /// Per-component quantisation step, metres per unit beta per `i16` step.
    pub scale: Vec<f32>,
    /// Quantised shape directions, layout `[(v·3 + c)·K + k]`.
    pub shapedirs_q: Vec<i16>,
    /// Sparse skinning weights per vertex.
    pub weights: Vec<Vec<(u8, f32)>>,
    /// Sparse joint regressor rows.
    pub j_regressor: Vec<Vec<(u16, f32)>>,
    /// T-posed mean-shape joints, metres.
    pub j_template: Vec<[f32; 3]>,
    /// Joint shape directions, layout `[(j·3 + c)·K + k]`.
    pub j_shapedirs: Vec<f32>,
    /// BEHAVE part label per vertex.
    pub parts: Vec<u8>,
    /// OpenPose BODY_25 sources.
    pub keypoints: Vec<KeypointSource>,
}

impl OpenAsset {
    /// Dequantised shape direction value at `[(v·3 + c)·K + k]`.
    pub fn shapedir(&self, idx: usize) -> f64 {
        self.shapedirs_q[idx] as f64 * self.scale[idx % self.num_betas] as f64
    }
}

fn put_u32(b: &mut Vec<u8>, x: u32) {
    b.extend_from_slice(&x.to_le_bytes());
}

fn put_str(b: &mut Vec<u8>, s: &str) {
    put_u32(b, s.len() as u32);
    b.extend_from_slice(s.as_bytes());
}

fn put_f32s(b: &mut Vec<u8>, xs: impl IntoIterator<Item = f32>) {
    for x in xs {
        b.extend_from_slice(&x.to_le_bytes());
    }
}

/// Encodes a variant (compressed).
pub fn encode(a: &OpenAsset) -> Result<Vec<u8>> {
    let (v, k, j) = (a.v_template.len(), a.num_betas, a.j_template.len());
    let mut p = Vec::new();
    for x in [v, a.faces.len(), j, k] {
        put_u32(&mut p, x as u32);
    }
    put_str(&mut p, &a.name);
    put_str(&mut p, &a.metadata);
    put_f32s(&mut p, a.v_template.iter().flatten().copied());
    put_f32s(&mut p, a.scale.iter().copied());
    let mut planes = [Vec::with_capacity(v * 3 * k), Vec::with_capacity(v * 3 * k)];
    for kk in 0..k {
        for r in 0..v * 3 {
            let b = a.shapedirs_q[r * k + kk].to_le_bytes();
            planes[0].push(b[0]);
            planes[1].push(b[1]);
        }
    }
    p.extend_from_slice(&planes[0]);
    p.extend_from_slice(&planes[1]);
    for f in &a.faces {
        for &i in f {
            p.extend_from_slice(&i.to_le_bytes());
        }
    }
    p.extend(a.weights.iter().map(|w| w.len() as u8));
    p.extend(a.weights.iter().flatten().map(|x| x.0));
    put_f32s(&mut p, a.weights.iter().flatten().map(|x| x.1));
    for r in &a.j_regressor {
        p.extend_from_slice(&(r.len() as u16).to_le_bytes());
    }
    for &(i, _) in a.j_regressor.iter().flatten() {
        p.extend_from_slice(&i.to_le_bytes());
    }
    put_f32s(&mut p, a.j_regressor.iter().flatten().map(|x| x.1));
    put_f32s(&mut p, a.j_template.iter().flatten().copied());
    put_f32s(&mut p, a.j_shapedirs.iter().copied());
    p.extend_from_slice(&a.parts);
    p.push(a.keypoints.len() as u8);
    for kp in &a.keypoints {
        match kp {
            KeypointSource::Missing => p.push(0),
            KeypointSource::Joint(i) => {
                p.push(1);
                p.extend_from_slice(&(*i as u16).to_le_bytes());
            }
            KeypointSource::Vertices(list) => {
                p.push(2);
                p.extend_from_slice(&(list.len() as u16).to_le_bytes());
                for &(i, w) in list {
                    p.extend_from_slice(&(i as u16).to_le_bytes());
                    p.extend_from_slice(&(w as f32).to_le_bytes());
                }
            }
        }
    }
    let mut out = MAGIC.to_vec();
    put_u32(&mut out, VERSION);
    put_u32(&mut out, p.len() as u32);
    let mut enc = flate2::write::ZlibEncoder::new(out, flate2::Compression::best());
    enc.write_all(&p)
        .and_then(|_| enc.finish())
        .map_err(|e| OpenError::Build(format!("compressing asset: {e}")))
}

/// A bounds-checked little-endian reader over the payload.
struct Reader<'a> {
    name: &'a str,
    buf: &'a [u8],
    pos: usize,
}

impl<'a> Reader<'a> {
    fn take(&mut self, n: usize, what: &str) -> Result<&'a [u8]> {
        let end = self.pos.checked_add(n).filter(|&e| e <= self.buf.len());
        let end = end.ok_or_else(|| OpenError::Asset {
            name: self.name.to_string(),
            msg: format!("truncated in field `{what}`"),
        })?;
        let s = &self.buf[self.pos..end];
        self.pos = end;
        Ok(s)
    }
    fn u8s(&mut self, n: usize, what: &str) -> Result<Vec<u8>> {
        Ok(self.take(n, what)?.to_vec())
    }
    fn u16s(&mut self, n: usize, what: &str) -> Result<Vec<u16>> {
        let b = self.take(n.saturating_mul(2), what)?;
        Ok(b.chunks_exact(2).map(|c| u16::from_le_bytes([c[0], c[1]])).collect())
    }
    fn u32(&mut self, what: &str) -> Result<u32> {
        let b = self.take(4, what)?;
        Ok(u32::from_le_bytes([b[0], b[1], b[2], b[3]]))
    }
    fn f32s(&mut self, n: usize, what: &str) -> Result<Vec<f32>> {
        let b = self.take(n.saturating_mul(4), what)?;
        let v: Vec<f32> =
            b.chunks_exact(4).map(|c| f32::from_le_bytes([c[0], c[1], c[2], c[3]])).collect();
        if v.iter().any(|x| !x.is_finite()) {
            return Err(self.bad(&format!("non-finite value in field `{what}`")));
        }
        Ok(v)
    }
    fn string(&mut self, what: &str) -> Result<String> {
        let n = self.u32(what)? as usize;
        String::from_utf8(self.take(n, what)?.to_vec())
            .map_err(|_| self.bad(&format!("`{what}` is not UTF-8")))
    }
    fn bad(&self, msg: &str) -> OpenError {
        OpenError::Asset { name: self.name.to_string(), msg: msg.to_string() }
    }
}

fn triples<T: Copy>(v: Vec<T>) -> Vec<[T; 3]> {
    v.chunks_exact(3).map(|c| [c[0], c[1], c[2]]).collect()
}

/// Decodes a variant; `name` is used in error messages.
pub fn decode(bytes: &[u8], name: &str) -> Result<OpenAsset> {
    let bad = |msg: String| OpenError::Asset { name: name.to_string(), msg };
    if bytes.len() < 16 || &bytes[..8] != MAGIC {
        return Err(bad("bad magic (not an open-body asset)".into()));
    }
    let version = u32::from_le_bytes([bytes[8], bytes[9], bytes[10], bytes[11]]);
    if version != VERSION {
        return Err(bad(format!("version {version}, expected {VERSION}")));
    }
    let len = u32::from_le_bytes([bytes[12], bytes[13], bytes[14], bytes[15]]) as usize;
    let mut payload = Vec::with_capacity(len.min(1 << 26));
    flate2::read::ZlibDecoder::new(&bytes[16..])
        .take(len as u64 + 1)
        .read_to_end(&mut payload)
        .map_err(|e| bad(format!("corrupt compressed payload: {e}")))?;
    if payload.len() != len {
        return Err(bad(format!("payload is {} bytes, header says {len}", payload.len())));
    }
    let mut r = Reader { name, buf: &payload, pos: 0 };
    let v = r.u32("V")? as usize;
    let f = r.u32("F")? as usize;
    let j = r.u32("J")? as usize;
    let k = r.u32("K")? as usize;
    if v == 0 || v > u16::MAX as usize + 1 || k == 0 || j == 0 || j > 255 {
        return Err(bad(format!("implausible counts V {v}, J {j}, K {k}")));
    }
    let name_s = r.string("name")?;
    let metadata = r.string("metadata")?;
    let v_template = triples(r.f32s(v * 3, "v_template")?);
    let scale = r.f32s(k, "scale")?;
    let lo = r.u8s(v * 3 * k, "shapedirs")?;
    let hi = r.u8s(v * 3 * k, "shapedirs")?;
    let mut shapedirs_q = vec![0i16; v * 3 * k];
    for kk in 0..k {
        for row in 0..v * 3 {
            let s = kk * v * 3 + row;
            shapedirs_q[row * k + kk] = i16::from_le_bytes([lo[s], hi[s]]);
        }
    }
    let faces = triples(r.u16s(f * 3, "faces")?);
    if faces.iter().flatten().any(|&i| i as usize >= v) {
        return Err(bad("face index out of range".into()));
    }
    let counts = r.u8s(v, "weights.count")?;
    let n: usize = counts.iter().map(|&c| c as usize).sum();
    let joints = r.u8s(n, "weights.joint")?;
    let values = r.f32s(n, "weights.weight")?;
    if joints.iter().any(|&x| x as usize >= j) {
        return Err(bad("skinning joint out of range".into()));
    }
    let mut weights = Vec::with_capacity(v);
    let mut at = 0;
    for &c in &counts {
        let c = c as usize;
        weights.push((at..at + c).map(|i| (joints[i], values[i])).collect());
        at += c;
    }
    let rcounts = r.u16s(j, "j_regressor.count")?;
    let m: usize = rcounts.iter().map(|&c| c as usize).sum();
    let rv = r.u16s(m, "j_regressor.vertex")?;
    let rw = r.f32s(m, "j_regressor.weight")?;
    if rv.iter().any(|&x| x as usize >= v) {
        return Err(bad("regressor vertex out of range".into()));
    }
    let mut j_regressor = Vec::with_capacity(j);
    let mut at = 0;
    for &c in &rcounts {
        let c = c as usize;
        j_regressor.push((at..at + c).map(|i| (rv[i], rw[i])).collect());
        at += c;
    }
    let j_template = triples(r.f32s(j * 3, "j_template")?);
    let j_shapedirs = r.f32s(j * 3 * k, "j_shapedirs")?;
    let parts = r.u8s(v, "parts")?;
    let nk = r.u8s(1, "keypoints")?[0] as usize;
    let mut keypoints = Vec::with_capacity(nk);
    for _ in 0..nk {
        let kp = match r.u8s(1, "keypoints.tag")?[0] {
            0 => KeypointSource::Missing,
            1 => KeypointSource::Joint(r.u16s(1, "keypoints.joint")?[0] as usize),
            2 => {
                let c = r.u16s(1, "keypoints.count")?[0] as usize;
                let mut list = Vec::with_capacity(c);
                for _ in 0..c {
                    let i = r.u16s(1, "keypoints.vertex")?[0] as u32;
                    let w = r.f32s(1, "keypoints.weight")?[0] as f64;
                    list.push((i, w));
                }
                KeypointSource::Vertices(list)
            }
            t => return Err(bad(format!("unknown keypoint tag {t}"))),
        };
        keypoints.push(kp);
    }
    if r.pos != payload.len() {
        return Err(bad("trailing bytes after keypoints".into()));
    }
    Ok(OpenAsset {
        name: name_s,
        metadata,
        v_template,
        faces,
        num_betas: k,
        scale,
        shapedirs_q,
        weights,
        j_regressor,
        j_template,
        j_shapedirs,
        parts,
        keypoints,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn tiny() -> OpenAsset {
        OpenAsset {
            name: "t".into(),
            metadata: "{}".into(),
            v_template: vec![[0.0, 1.0, 2.0], [3.0, 4.0, 5.5], [1.0, 1.0, 1.0]],
            faces: vec![[0, 1, 2]],
            num_betas: 2,
            scale: vec![1e-4, 2e-4],
            shapedirs_q: (0..18).map(|i| (i * 1000 - 9000) as i16).collect(),
            weights: vec![vec![(0, 1.0)], vec![(0, 0.5), (1, 0.5)], vec![(1, 1.0)]],
            j_regressor: vec![vec![(0, 0.5), (1, 0.5)], vec![(2, 1.0)]],
            j_template: vec![[0.1, 0.2, 0.3], [0.0, 0.0, 0.0]],
            j_shapedirs: (0..12).map(|i| i as f32 * 0.01).collect(),
            parts: vec![0, 11, 3],
            keypoints: vec![
                KeypointSource::Joint(1),
                KeypointSource::Missing,
                KeypointSource::Vertices(vec![(2, 0.25), (0, 0.75)]),
            ],
        }
    }

    #[test]
    fn round_trip_is_exact() {
        let a = tiny();
        let bytes = encode(&a).unwrap();
        assert_eq!(decode(&bytes, "t").unwrap(), a);
        assert!((a.shapedir(3) - (-6000.0 * 2e-4f32 as f64)).abs() < 1e-9);
    }

    #[test]
    fn corruption_gives_errors_not_panics() {
        let bytes = encode(&tiny()).unwrap();
        for cut in [0, 8, 15, 20, bytes.len() - 1] {
            assert!(decode(&bytes[..cut], "t").is_err(), "cut {cut}");
        }
        let mut wrong = bytes.clone();
        wrong[8] = 9;
        assert!(decode(&wrong, "t").unwrap_err().to_string().contains("version"));
        let mut flipped = bytes.clone();
        let n = flipped.len();
        flipped[n / 2] ^= 0x5a;
        assert!(decode(&flipped, "t").is_err());
        let mut bad = tiny();
        bad.faces = vec![[0, 1, 7]];
        assert!(decode(&encode(&bad).unwrap(), "t").is_err());
    }
}
