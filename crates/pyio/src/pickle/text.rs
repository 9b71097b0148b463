//! Decoding helpers for pickle text forms: latin-1, protocol-0 literals, long integers.

use crate::value::Value;

/// Decodes bytes as latin-1 (each byte is the code point U+00XX).
pub(super) fn latin1_decode(b: &[u8]) -> String {
    b.iter().map(|&c| c as char).collect()
}

/// Encodes text as latin-1; `None` if a character is above U+00FF. Works on the UTF-8 bytes
/// directly (payloads of numpy arrays pickled by Python 3 are large latin-1 strings).
pub(super) fn latin1_encode(s: &str) -> Option<Vec<u8>> {
    let b = s.as_bytes();
    let mut out = vec![0u8; b.len()];
    let (mut i, mut j) = (0, 0);
    while i < b.len() {
        // Copy ASCII runs eight bytes at a time.
        if i + 8 <= b.len() && j + 8 <= out.len() {
            let mut w = [0u8; 8];
            w.copy_from_slice(&b[i..i + 8]);
            if u64::from_ne_bytes(w) & 0x8080_8080_8080_8080 == 0 {
                out[j..j + 8].copy_from_slice(&w);
                i += 8;
                j += 8;
                continue;
            }
        }
        let c = b[i];
        if c < 0x80 {
            out[j] = c;
            i += 1;
        } else if c == 0xc2 || c == 0xc3 {
            // Valid UTF-8 guarantees a continuation byte follows.
            let next = *b.get(i + 1)?;
            out[j] = ((c & 0x03) << 6) | (next & 0x3f);
            i += 2;
        } else {
            return None;
        }
        j += 1;
    }
    out.truncate(j);
    Some(out)
}

/// A little-endian two's-complement integer (LONG1/LONG4 payload).
pub(super) fn long_from_le(b: &[u8]) -> Value {
    if b.is_empty() {
        return Value::Int(0);
    }
    let negative = b[b.len() - 1] & 0x80 != 0;
    let fill = if negative { 0xff } else { 0x00 };
    // Drop redundant sign-extension bytes, then fit into i64 when possible.
    let mut n = b.len();
    while n > 1 && b[n - 1] == fill && (b[n - 2] & 0x80 != 0) == negative {
        n -= 1;
    }
    if n <= 8 {
        let mut a = [fill; 8];
        a[..n].copy_from_slice(&b[..n]);
        Value::Int(i64::from_le_bytes(a))
    } else {
        Value::BigInt(b[..n].to_vec())
    }
}

/// Parses a decimal integer (protocol-0 INT/LONG), falling back to [`Value::BigInt`] beyond i64.
pub(super) fn parse_int(s: &str) -> Option<Value> {
    if let Ok(v) = s.parse::<i64>() {
        return Some(Value::Int(v));
    }
    let v: i128 = s.parse().ok()?;
    Some(long_from_le(&v.to_le_bytes()))
}

/// Decodes a Python-2 `repr` string literal (`'...'` or `"..."` with backslash escapes).
pub(super) fn unquote_py2(line: &[u8]) -> Option<Vec<u8>> {
    let line = line.strip_suffix(b"\r").unwrap_or(line);
    if line.len() < 2 {
        return None;
    }
    let q = line[0];
    if (q != b'\'' && q != b'"') || line[line.len() - 1] != q {
        return None;
    }
    let body = &line[1..line.len() - 1];
    let mut out = Vec::with_capacity(body.len());
    let mut i = 0;
    while i < body.len() {
        let c = body[i];
        i += 1;
        if c != b'\\' {
            out.push(c);
            continue;
        }
        let e = *body.get(i)?;
        i += 1;
        match e {
            b'\\' | b'\'' | b'"' => out.push(e),
            b'n' => out.push(b'\n'),
            b'r' => out.push(b'\r'),
            b't' => out.push(b'\t'),
            b'a' => out.push(7),
            b'b' => out.push(8),
            b'f' => out.push(12),
            b'v' => out.push(11),
            b'\n' => {}
            b'x' => {
                let h = body.get(i..i + 2)?;
                out.push(u8::from_str_radix(std::str::from_utf8(h).ok()?, 16).ok()?);
                i += 2;
            }
            b'0'..=b'7' => {
                let mut v = (e - b'0') as u32;
                for _ in 0..2 {
                    match body.get(i) {
                        Some(&d @ b'0'..=b'7') => {
                            v = v * 8 + (d - b'0') as u32;
                            i += 1;
                        }
                        _ => break,
                    }
                }
                out.push((v & 0xff) as u8);
            }
            other => {
                out.push(b'\\');
                out.push(other);
            }
        }
    }
    Some(out)
}

/// Decodes Python's `raw-unicode-escape` (protocol-0 UNICODE): bytes are latin-1 code points,
/// except `\uXXXX` and `\UXXXXXXXX` escapes.
pub(super) fn raw_unicode_escape(b: &[u8]) -> Option<String> {
    let mut out = String::with_capacity(b.len());
    let mut i = 0;
    while i < b.len() {
        let c = b[i];
        if c == b'\\' && matches!(b.get(i + 1), Some(b'u') | Some(b'U')) {
            let n = if b[i + 1] == b'u' { 4 } else { 8 };
            let hex = b.get(i + 2..i + 2 + n)?;
            let cp = u32::from_str_radix(std::str::from_utf8(hex).ok()?, 16).ok()?;
            out.push(char::from_u32(cp)?);
            i += 2 + n;
        } else {
            out.push(c as char);
            i += 1;
        }
    }
    Some(out)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn longs_decode_like_python() {
        // Values from pickle.encode_long in CPython.
        assert_eq!(long_from_le(&[]), Value::Int(0));
        assert_eq!(long_from_le(&[0xff]), Value::Int(-1));
        assert_eq!(long_from_le(&[0xff, 0x00]), Value::Int(255));
        assert_eq!(long_from_le(&[0x00, 0xff]), Value::Int(-256));
        assert_eq!(long_from_le(&[0xff, 0xff, 0xff, 0xff, 0x00]), Value::Int(4294967295));
        let big = [0u8, 0, 0, 0, 0, 0, 0, 0, 1]; // 2**64
        assert_eq!(long_from_le(&big), Value::BigInt(big.to_vec()));
        assert_eq!(parse_int("-12"), Some(Value::Int(-12)));
        assert_eq!(parse_int("18446744073709551616"), Some(Value::BigInt(big.to_vec())));
        assert_eq!(parse_int("x"), None);
    }

    #[test]
    fn py2_literals() {
        assert_eq!(unquote_py2(br"'a\'b\x00\n\\'").unwrap(), b"a'b\x00\n\\");
        assert_eq!(unquote_py2(br#""it's""#).unwrap(), b"it's");
        assert_eq!(unquote_py2(br"'\101'").unwrap(), b"A");
        assert!(unquote_py2(b"'open").is_none());
        assert!(unquote_py2(br"'\x4'").is_none());
        assert_eq!(raw_unicode_escape(b"a\\u00e9\xe9\\U0001F600").unwrap(), "aéé😀");
        assert!(raw_unicode_escape(b"\\u12").is_none());
        assert_eq!(latin1_encode("é\u{ff}").unwrap(), vec![0xe9, 0xff]);
        assert!(latin1_encode("€").is_none());
    }
}
