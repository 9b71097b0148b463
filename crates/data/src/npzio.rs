//! `.npz` archives that mix numeric arrays (encoded by `behave_pyio::npy`) with numpy
//! unicode-string arrays (`<U n`), as in BEHAVE's 30 fps `smpl_fit_all.npz` (`gender`,
//! `frame_times`). `behave_pyio` has no string dtype, so this module encodes and decodes the
//! `<U` / `|S` npy payloads itself and builds the zip container with the `zip` crate.

use std::collections::BTreeMap;
use std::io::{Cursor, Write};
use std::path::Path;

use behave_pyio::{NdArray, Value};

use crate::error::{DataError, Result};

/// One entry of an npz archive.
#[derive(Debug, Clone, PartialEq)]
pub enum NpzEntry {
    /// A numeric, boolean or object array.
    Array(NdArray),
    /// A string array (`<U n` or `|S n`, or an object array of `str`), C order.
    Strings {
        /// Shape (empty for a 0-d scalar such as `gender`).
        shape: Vec<usize>,
        /// The strings.
        values: Vec<String>,
    },
}

impl NpzEntry {
    /// The numeric array, if this entry is one.
    pub fn array(&self) -> Option<&NdArray> {
        match self {
            NpzEntry::Array(a) => Some(a),
            NpzEntry::Strings { .. } => None,
        }
    }
    /// The strings, if this entry is a string array (object arrays of `str` count).
    pub fn strings(&self) -> Option<Vec<String>> {
        match self {
            NpzEntry::Strings { values, .. } => Some(values.clone()),
            NpzEntry::Array(a) => {
                let objs = a.as_objects()?;
                objs.iter().map(|v| v.as_str().map(str::to_string)).collect()
            }
        }
    }
}

/// Encodes a `<U n` npy array (UCS-4 little endian, `n` = longest string in code points).
pub fn string_npy(shape: &[usize], values: &[String]) -> Result<Vec<u8>> {
    let count: usize = shape.iter().product();
    if count != values.len() {
        return Err(DataError::Invalid(format!(
            "string array of shape {shape:?} needs {count} values, got {}",
            values.len()
        )));
    }
    let n = values.iter().map(|s| s.chars().count()).max().unwrap_or(0).max(1);
    let shape_txt = match shape.len() {
        0 => "()".to_string(),
        1 => format!("({},)", shape[0]),
        _ => format!("({})", shape.iter().map(|d| d.to_string()).collect::<Vec<_>>().join(", ")),
    };
    let mut header =
        format!("{{'descr': '<U{n}', 'fortran_order': False, 'shape': {shape_txt}, }}");
    // numpy pads so that magic (6) + version (2) + length (2) + header is a multiple of 64.
    let total = 10 + header.len() + 1;
    header.push_str(&" ".repeat((64 - total % 64) % 64));
    header.push('\n');
    let mut out = Vec::with_capacity(10 + header.len() + 4 * n * count);
    out.extend_from_slice(b"\x93NUMPY\x01\x00");
    out.extend_from_slice(&(header.len() as u16).to_le_bytes());
    out.extend_from_slice(header.as_bytes());
    for s in values {
        let mut k = 0;
        for c in s.chars() {
            out.extend_from_slice(&(c as u32).to_le_bytes());
            k += 1;
        }
        out.extend(std::iter::repeat_n(0u8, 4 * (n - k)));
    }
    Ok(out)
}

/// Decodes a `<U n`, `>U n` or `|S n` npy payload; `None` when the header is not a string dtype
/// (then the bytes are a numeric npy for `behave_pyio::npy::from_bytes`).
fn decode_string_npy(bytes: &[u8]) -> Option<std::result::Result<NpzEntry, String>> {
    if bytes.len() < 10 || &bytes[..6] != b"\x93NUMPY" {
        return None;
    }
    let (hlen, start) = match bytes[6] {
        1 => (u16::from_le_bytes([bytes[8], bytes[9]]) as usize, 10),
        _ => {
            if bytes.len() < 12 {
                return None;
            }
            (u32::from_le_bytes([bytes[8], bytes[9], bytes[10], bytes[11]]) as usize, 12)
        }
    };
    let header = std::str::from_utf8(bytes.get(start..start + hlen)?).ok()?;
    let d = header.find("'descr'")?;
    let rest = &header[d + 7..];
    let q1 = rest.find('\'')? + 1;
    let q2 = rest[q1..].find('\'')? + q1;
    let descr = &rest[q1..q2];
    let (big, kind, n) = {
        let b = descr.as_bytes();
        let (big, off) = match b.first()? {
            b'<' | b'|' | b'=' => (false, 1),
            b'>' => (true, 1),
            _ => (false, 0),
        };
        let kind = *b.get(off)?;
        if kind != b'U' && kind != b'S' {
            return None;
        }
        let n: usize = descr[off + 1..].parse().ok()?;
        (big, kind, n)
    };
    Some((|| {
        if header.contains("'fortran_order': True") {
            return Err("Fortran-ordered string arrays are not supported".to_string());
        }
        let s = header.find("'shape'").ok_or("missing shape")?;
        let open = header[s..].find('(').ok_or("bad shape")? + s + 1;
        let close = header[open..].find(')').ok_or("bad shape")? + open;
        let shape: Vec<usize> = header[open..close]
            .split(',')
            .map(str::trim)
            .filter(|p| !p.is_empty())
            .map(|p| p.parse::<usize>().map_err(|_| "bad shape extent".to_string()))
            .collect::<std::result::Result<_, _>>()?;
        let count: usize = shape.iter().product();
        let item = if kind == b'U' { 4 * n } else { n };
        let data = &bytes[start + hlen..];
        if data.len() < item * count {
            return Err(format!(
                "truncated string data: {} bytes for {count} × {item}",
                data.len()
            ));
        }
        let mut values = Vec::with_capacity(count);
        for i in 0..count {
            let cell = &data[i * item..(i + 1) * item];
            let s: String = if kind == b'U' {
                cell.chunks_exact(4)
                    .map(|c| {
                        let a = [c[0], c[1], c[2], c[3]];
                        if big { u32::from_be_bytes(a) } else { u32::from_le_bytes(a) }
                    })
                    .take_while(|&c| c != 0)
                    .map(|c| char::from_u32(c).unwrap_or('\u{fffd}'))
                    .collect()
            } else {
                cell.iter().take_while(|&&b| b != 0).map(|&b| b as char).collect()
            };
            values.push(s);
        }
        Ok(NpzEntry::Strings { shape, values })
    })())
}

/// Builds an `.npz` from entries (deflated when `compressed`, as `np.savez_compressed`).
pub fn to_bytes(items: &[(&str, &NpzEntry)], compressed: bool) -> Result<Vec<u8>> {
    let mut zip = zip::ZipWriter::new(Cursor::new(Vec::new()));
    let method =
        if compressed { zip::CompressionMethod::Deflated } else { zip::CompressionMethod::Stored };
    let opts =
        zip::write::SimpleFileOptions::default().compression_method(method).large_file(false);
    let zerr = |e: zip::result::ZipError| DataError::Invalid(format!("npz container: {e}"));
    for (key, entry) in items {
        let bytes = match entry {
            NpzEntry::Array(a) => behave_pyio::npy::to_bytes(a)?,
            NpzEntry::Strings { shape, values } => string_npy(shape, values)?,
        };
        zip.start_file(format!("{key}.npy"), opts).map_err(zerr)?;
        zip.write_all(&bytes).map_err(|e| DataError::Invalid(format!("npz container: {e}")))?;
    }
    Ok(zip.finish().map_err(zerr)?.into_inner())
}

/// Reads every entry of an `.npz` file; errors name the file and the key.
pub fn read(path: &Path) -> Result<BTreeMap<String, NpzEntry>> {
    let bytes = crate::error::read_bytes(path)?;
    read_bytes(path, &bytes)
}

/// Reads every entry of in-memory `.npz` bytes; `path` names the file in errors.
pub fn read_bytes(path: &Path, bytes: &[u8]) -> Result<BTreeMap<String, NpzEntry>> {
    // The archive reader of behave-pyio checks every entry's declared size, compression ratio
    // and the archive's total before inflating (zip bombs), so nothing here allocates from a
    // declared size.
    let mut zip =
        behave_pyio::npz::NpzReader::from_bytes(bytes.to_vec(), &path.display().to_string())
            .map_err(|e| DataError::field(path, "<zip>", e.to_string()))?;
    let mut out = BTreeMap::new();
    for key in zip.keys() {
        let buf =
            zip.read_raw(&key).map_err(|e| DataError::field(path, key.clone(), e.to_string()))?;
        let entry = match decode_string_npy(&buf) {
            Some(Ok(e)) => e,
            Some(Err(msg)) => return Err(DataError::field(path, key, msg)),
            None => NpzEntry::Array(
                behave_pyio::npy::from_bytes(&buf)
                    .map_err(|e| DataError::field(path, key.clone(), e.to_string()))?,
            ),
        };
        out.insert(key, entry);
    }
    Ok(out)
}

/// The numeric array under `key` as f64 with its shape; errors name the file and key.
pub fn require_f64(
    path: &Path,
    map: &BTreeMap<String, NpzEntry>,
    key: &str,
) -> Result<(Vec<usize>, Vec<f64>)> {
    let e = map.get(key).ok_or_else(|| DataError::field(path, key, "missing array"))?;
    let a =
        e.array().ok_or_else(|| DataError::field(path, key, "is a string array, want numbers"))?;
    let v = a.to_f64().map_err(|err| DataError::field(path, key, err.to_string()))?;
    if let Some(i) = v.iter().position(|x| !x.is_finite()) {
        return Err(DataError::field(path, key, format!("element {i} is {}", v[i])));
    }
    Ok((a.shape.clone(), v))
}

/// The strings under `key`; errors name the file and key.
pub fn require_strings(
    path: &Path,
    map: &BTreeMap<String, NpzEntry>,
    key: &str,
) -> Result<Vec<String>> {
    let e = map.get(key).ok_or_else(|| DataError::field(path, key, "missing array"))?;
    e.strings().ok_or_else(|| DataError::field(path, key, "not a string array"))
}

/// Wraps a [`Value`] string list as an object entry (what `np.savez` of a Python list of
/// mixed objects would give); used only by tests of the object-array fallback.
pub fn object_strings(values: &[&str]) -> Result<NpzEntry> {
    let objs: Vec<Value> = values.iter().map(|s| Value::Str(s.to_string())).collect();
    Ok(NpzEntry::Array(NdArray::from_objects(&[objs.len()], objs)?))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn string_npy_matches_numpy_bytes() {
        // np.save of np.array(['t0003.000', 't0003.033']) starts with this header.
        let b = string_npy(&[2], &["t0003.000".into(), "t0003.033".into()]).unwrap();
        let hlen = u16::from_le_bytes([b[8], b[9]]) as usize;
        assert_eq!((10 + hlen) % 64, 0);
        let h = std::str::from_utf8(&b[10..10 + hlen]).unwrap();
        assert!(h.starts_with("{'descr': '<U9', 'fortran_order': False, 'shape': (2,), }"), "{h}");
        assert!(h.ends_with('\n'));
        assert_eq!(b.len(), 10 + hlen + 2 * 9 * 4);
        assert_eq!(&b[10 + hlen..10 + hlen + 4], &[b't', 0, 0, 0]);
    }

    #[test]
    fn npz_round_trip_mixed() {
        let a = NdArray::from_f32(&[2, 3], vec![1.0f32, 2.0, 3.0, 4.0, 5.0, 6.0]).unwrap();
        let arr = NpzEntry::Array(a.clone());
        let s = NpzEntry::Strings { shape: vec![], values: vec!["female".into()] };
        let t =
            NpzEntry::Strings { shape: vec![3], values: vec!["a".into(), "bé".into(), "".into()] };
        for compressed in [false, true] {
            let bytes = to_bytes(&[("x", &arr), ("gender", &s), ("t", &t)], compressed).unwrap();
            let m = read_bytes(Path::new("m.npz"), &bytes).unwrap();
            assert_eq!(m["x"], arr);
            assert_eq!(m["gender"], s);
            assert_eq!(m["t"].strings().unwrap(), vec!["a", "bé", ""]);
            let (shape, v) = require_f64(Path::new("m.npz"), &m, "x").unwrap();
            assert_eq!((shape, v), (vec![2, 3], vec![1.0, 2.0, 3.0, 4.0, 5.0, 6.0]));
            let e = require_f64(Path::new("m.npz"), &m, "nope").unwrap_err().to_string();
            assert!(e.contains("m.npz") && e.contains("nope"), "{e}");
        }
        assert!(read_bytes(Path::new("bad.npz"), b"PK\x03\x04junk").is_err());
    }
}
