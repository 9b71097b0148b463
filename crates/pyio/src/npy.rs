//! `.npy` files: numpy's single-array format (format versions 1.0, 2.0 and 3.0; numeric dtypes
//! in either byte order and memory order; object arrays stored as a pickle after the header).

use std::path::Path;

use crate::array::{ArrayData, DType, NdArray, checked_count};
use crate::error::{Error, Result};
use crate::value::Value;

const MAGIC: &[u8] = b"\x93NUMPY";

/// Reads the `.npy` file at `path`; errors are prefixed with the path.
pub fn read(path: impl AsRef<Path>) -> Result<NdArray> {
    let path = path.as_ref();
    let bytes =
        std::fs::read(path).map_err(|source| Error::Io { path: path.to_path_buf(), source })?;
    from_bytes(&bytes).map_err(|e| e.context(path.display().to_string()))
}

/// Writes `array` to `path` as `.npy`, atomically (temporary file + rename).
pub fn write(path: impl AsRef<Path>, array: &NdArray) -> Result<()> {
    let path = path.as_ref();
    let bytes = to_bytes(array)?;
    behave_jobs::atomic_write(path, &bytes).map_err(|e| Error::Format(e.to_string()))
}

/// The parsed header of an `.npy` payload.
struct Header {
    descr: String,
    fortran: bool,
    shape: Vec<usize>,
}

/// Parses an in-memory `.npy` payload.
pub fn from_bytes(bytes: &[u8]) -> Result<NdArray> {
    let (header, data) = split_header(bytes)?;
    let n = checked_count(&header.shape).map_err(|e| Error::Npy(e.to_string()))?;
    let Some((dt, endian)) = DType::parse(&header.descr) else {
        return Err(Error::Npy(format!("unsupported dtype `{}`", header.descr)));
    };
    if dt == DType::Object {
        let value = crate::pickle::load(data).map_err(|e| e.context("npy object array"))?;
        let arr = match value {
            Value::Array(a) if a.dtype() == DType::Object => a,
            other => {
                return Err(Error::Npy(format!(
                    "object array payload is a {} rather than an object ndarray",
                    other.kind()
                )));
            }
        };
        if arr.shape != header.shape {
            return Err(Error::Npy(format!(
                "object array payload has shape {:?}, header says {:?}",
                arr.shape, header.shape
            )));
        }
        return Ok(arr);
    }
    let need = n
        .checked_mul(dt.itemsize())
        .ok_or_else(|| Error::Npy(format!("shape {:?} is too large", header.shape)))?;
    if data.len() < need {
        return Err(Error::Npy(format!(
            "truncated: shape {:?} of `{}` needs {} data bytes, found {}",
            header.shape,
            header.descr,
            need,
            data.len()
        )));
    }
    if data.len() > need {
        return Err(Error::Npy(format!(
            "{} trailing bytes after the array data",
            data.len() - need
        )));
    }
    let mut values = ArrayData::from_raw(dt, endian, &data[..need])?;
    if header.fortran {
        values = values.fortran_to_c(&header.shape);
    }
    NdArray::new(header.shape, values)
}

fn split_header(bytes: &[u8]) -> Result<(Header, &[u8])> {
    if bytes.len() < 10 || &bytes[..6] != MAGIC {
        return Err(Error::Npy("not an .npy payload (bad magic)".into()));
    }
    let (hlen, start): (usize, usize) = match bytes[6] {
        1 => (u16::from_le_bytes([bytes[8], bytes[9]]) as usize, 10),
        2 | 3 => {
            if bytes.len() < 12 {
                return Err(Error::Npy("truncated header".into()));
            }
            (u32::from_le_bytes([bytes[8], bytes[9], bytes[10], bytes[11]]) as usize, 12)
        }
        v => return Err(Error::Npy(format!("unsupported format version {v}"))),
    };
    let end = start
        .checked_add(hlen)
        .filter(|&e| e <= bytes.len())
        .ok_or_else(|| Error::Npy("truncated header".into()))?;
    let text = std::str::from_utf8(&bytes[start..end])
        .map_err(|_| Error::Npy("header is not text".into()))?;
    Ok((parse_header(text)?, &bytes[end..]))
}

/// Parses the header dict literal, e.g. `{'descr': '<f8', 'fortran_order': False, 'shape': (2, 3), }`.
fn parse_header(text: &str) -> Result<Header> {
    let bad = |m: &str| Error::Npy(format!("header `{}`: {m}", text.trim_end()));
    let body = text.trim().strip_prefix('{').and_then(|t| t.trim_end().strip_suffix('}'));
    let body = body.ok_or_else(|| bad("not a dict"))?;
    let mut descr = None;
    let mut fortran = None;
    let mut shape = None;
    let mut rest = body.trim_start();
    while !rest.is_empty() {
        let (key, after) = quoted(rest).ok_or_else(|| bad("expected a quoted key"))?;
        let after = after.trim_start().strip_prefix(':').ok_or_else(|| bad("expected `:`"))?;
        let after = after.trim_start();
        rest = match key {
            "descr" => {
                let (v, r) =
                    quoted(after).ok_or_else(|| bad("structured dtypes are not supported"))?;
                descr = Some(v.to_string());
                r
            }
            "fortran_order" => {
                if let Some(r) = after.strip_prefix("True") {
                    fortran = Some(true);
                    r
                } else if let Some(r) = after.strip_prefix("False") {
                    fortran = Some(false);
                    r
                } else {
                    return Err(bad("fortran_order is not True/False"));
                }
            }
            "shape" => {
                let inner = after.strip_prefix('(').ok_or_else(|| bad("shape is not a tuple"))?;
                let close = inner.find(')').ok_or_else(|| bad("unclosed shape tuple"))?;
                let mut dims = Vec::new();
                for part in inner[..close].split(',') {
                    let p = part.trim().trim_end_matches('L');
                    if !p.is_empty() {
                        dims.push(p.parse::<usize>().map_err(|_| bad("bad shape extent"))?);
                    }
                }
                shape = Some(dims);
                &inner[close + 1..]
            }
            _ => return Err(bad("unknown key")),
        };
        rest = rest.trim_start();
        rest = rest.strip_prefix(',').unwrap_or(rest).trim_start();
    }
    Ok(Header {
        descr: descr.ok_or_else(|| bad("missing `descr`"))?,
        fortran: fortran.ok_or_else(|| bad("missing `fortran_order`"))?,
        shape: shape.ok_or_else(|| bad("missing `shape`"))?,
    })
}

/// Splits a leading `'...'` or `"..."` literal off `s`.
fn quoted(s: &str) -> Option<(&str, &str)> {
    let q = s.chars().next().filter(|&c| c == '\'' || c == '"')?;
    let inner = &s[1..];
    let end = inner.find(q)?;
    Some((&inner[..end], &inner[end + 1..]))
}

/// Serialises `array` as `.npy` (format 1.0, or 2.0 for huge headers; little endian, C order).
/// Object arrays are written as numpy does: a protocol-2 pickle of the array after the header.
pub fn to_bytes(array: &NdArray) -> Result<Vec<u8>> {
    let n = checked_count(&array.shape)?;
    if n != array.len() {
        return Err(Error::Array(format!(
            "array of shape {:?} holds {} elements",
            array.shape,
            array.len()
        )));
    }
    let shape = match array.shape.as_slice() {
        [d] => format!("({d},)"),
        dims => {
            format!("({})", dims.iter().map(|d| d.to_string()).collect::<Vec<_>>().join(", "))
        }
    };
    let mut header = format!(
        "{{'descr': '{}', 'fortran_order': False, 'shape': {}, }}",
        array.dtype().descr(),
        shape
    );
    // Pad with spaces so that the data starts on a 64-byte boundary, ending with '\n'.
    let v1 = header.len() + 11 <= u16::MAX as usize;
    let prefix = if v1 { 10 } else { 12 };
    let total = (prefix + header.len() + 1).div_ceil(64) * 64;
    header.push_str(&" ".repeat(total - prefix - header.len() - 1));
    header.push('\n');
    let mut out = Vec::with_capacity(total + n * array.dtype().itemsize());
    out.extend_from_slice(MAGIC);
    if v1 {
        out.extend_from_slice(&[1, 0]);
        out.extend_from_slice(&(header.len() as u16).to_le_bytes());
    } else {
        out.extend_from_slice(&[2, 0]);
        out.extend_from_slice(&(header.len() as u32).to_le_bytes());
    }
    out.extend_from_slice(header.as_bytes());
    match array.data.to_le_bytes() {
        Some(raw) => out.extend_from_slice(&raw),
        None => out.extend_from_slice(&crate::pickle::dumps(&Value::Array(array.clone()))?),
    }
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn round_trip_and_header_alignment() {
        let a = NdArray::from_f32(&[2, 3], vec![1.0, 2.0, 3.0, 4.0, 5.0, -6.5]).unwrap();
        let b = to_bytes(&a).unwrap();
        let hlen = u16::from_le_bytes([b[8], b[9]]) as usize;
        assert_eq!((10 + hlen) % 64, 0);
        assert_eq!(b[10 + hlen - 1], b'\n');
        assert_eq!(from_bytes(&b).unwrap(), a);
        let s = NdArray::from_i64(&[], vec![7]).unwrap();
        assert_eq!(from_bytes(&to_bytes(&s).unwrap()).unwrap(), s);
        let one = NdArray::from_u8(&[3], vec![1, 2, 3]).unwrap();
        assert_eq!(from_bytes(&to_bytes(&one).unwrap()).unwrap(), one);
    }

    #[test]
    fn headers() {
        let h = parse_header("{'descr': '>i4', 'fortran_order': True, 'shape': (2, 3), }").unwrap();
        assert_eq!((h.descr.as_str(), h.fortran, h.shape), (">i4", true, vec![2, 3]));
        let h =
            parse_header("{\"shape\": (), \"fortran_order\": False, \"descr\": \"|b1\"}").unwrap();
        assert_eq!(h.shape, Vec::<usize>::new());
        assert!(
            parse_header("{'descr': [('a', '<f8')], 'fortran_order': False, 'shape': (1,)}")
                .is_err()
        );
        assert!(parse_header("{'descr': '<f8', 'shape': (1,)}").is_err());
        assert!(parse_header("{'descr': '<f8', 'fortran_order': False, 'shape': (-1,)}").is_err());
    }

    #[test]
    fn corrupt_payloads_error() {
        let a = NdArray::from_f64(&[4], vec![1.0, 2.0, 3.0, 4.0]).unwrap();
        let b = to_bytes(&a).unwrap();
        for cut in 0..b.len() {
            assert!(from_bytes(&b[..cut]).is_err(), "cut at {cut}");
        }
        let mut extra = b.clone();
        extra.push(0);
        assert!(from_bytes(&extra).is_err());
    }
}
