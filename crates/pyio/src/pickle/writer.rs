//! Protocol-2 pickle writer for plain data and numpy arrays, byte-compatible in form with what
//! CPython 3 writes (`numpy.core.multiarray._reconstruct`, `_codecs.encode` payloads), so that
//! `pickle.load` under numpy 1.x or 2.x returns real `ndarray`s with the right dtype and shape.

use crate::array::{ArrayData, DType, NdArray};
use crate::error::{Error, Result};
use crate::value::Value;

struct Writer {
    out: Vec<u8>,
}

impl Writer {
    fn op(&mut self, b: u8) {
        self.out.push(b);
    }

    fn global(&mut self, module: &str, name: &str) {
        self.op(b'c');
        self.out.extend_from_slice(module.as_bytes());
        self.op(b'\n');
        self.out.extend_from_slice(name.as_bytes());
        self.op(b'\n');
    }

    fn unicode(&mut self, s: &str) {
        self.unicode_header(s.len());
        self.out.extend_from_slice(s.as_bytes());
    }

    /// BINUNICODE length prefix; beyond 4 GiB, BINUNICODE8 (which CPython 3 reads in any
    /// protocol).
    fn unicode_header(&mut self, len: usize) {
        match u32::try_from(len) {
            Ok(n) => {
                self.op(b'X');
                self.out.extend_from_slice(&n.to_le_bytes());
            }
            Err(_) => {
                self.op(0x8d);
                self.out.extend_from_slice(&(len as u64).to_le_bytes());
            }
        }
    }

    fn int(&mut self, v: i64) {
        if (0..=0xff).contains(&v) {
            self.op(b'K');
            self.op(v as u8);
        } else if (0..=0xffff).contains(&v) {
            self.op(b'M');
            self.out.extend_from_slice(&(v as u16).to_le_bytes());
        } else if let Ok(v) = i32::try_from(v) {
            self.op(b'J');
            self.out.extend_from_slice(&v.to_le_bytes());
        } else {
            let bytes = v.to_le_bytes();
            let neg = v < 0;
            let mut n = 8;
            while n > 1
                && bytes[n - 1] == if neg { 0xff } else { 0 }
                && (bytes[n - 2] >= 0x80) == neg
            {
                n -= 1;
            }
            self.long1(&bytes[..n]);
        }
    }

    fn long1(&mut self, b: &[u8]) {
        if b.len() < 256 {
            self.op(0x8a);
            self.op(b.len() as u8);
        } else {
            self.op(0x8b);
            self.out.extend_from_slice(&(b.len() as i32).to_le_bytes());
        }
        self.out.extend_from_slice(b);
    }

    /// `bytes` as CPython 3 writes them in protocol 2: `_codecs.encode(latin1_text, 'latin1')`.
    fn bytes(&mut self, b: &[u8]) {
        self.global("_codecs", "encode");
        // BINUNICODE of the latin-1 decoding of `b`, UTF-8 encoded directly.
        let len = b.len() + b.iter().filter(|&&c| c >= 0x80).count();
        self.unicode_header(len);
        let start = self.out.len();
        self.out.resize(start + len, 0);
        let dst = &mut self.out[start..];
        let mut j = 0;
        for &c in b {
            if c < 0x80 {
                dst[j] = c;
                j += 1;
            } else {
                dst[j] = 0xc0 | (c >> 6);
                dst[j + 1] = 0x80 | (c & 0x3f);
                j += 2;
            }
        }
        self.unicode("latin1");
        self.op(0x86); // TUPLE2
        self.op(b'R');
    }

    fn dtype(&mut self, dt: DType) {
        let (typestr, order, flags) = match dt {
            DType::Bool => ("b1", "|", 0),
            DType::I8 => ("i1", "|", 0),
            DType::U8 => ("u1", "|", 0),
            DType::I16 => ("i2", "<", 0),
            DType::U16 => ("u2", "<", 0),
            DType::I32 => ("i4", "<", 0),
            DType::U32 => ("u4", "<", 0),
            DType::I64 => ("i8", "<", 0),
            DType::U64 => ("u8", "<", 0),
            DType::F32 => ("f4", "<", 0),
            DType::F64 => ("f8", "<", 0),
            DType::Object => ("O8", "|", 63),
        };
        self.global("numpy", "dtype");
        self.unicode(typestr);
        self.op(0x89); // NEWFALSE (align)
        self.op(0x88); // NEWTRUE (copy)
        self.op(0x87); // TUPLE3
        self.op(b'R');
        self.op(b'(');
        self.int(3);
        self.unicode(order);
        self.op(b'N');
        self.op(b'N');
        self.op(b'N');
        self.int(-1);
        self.int(-1);
        self.int(flags);
        self.op(b't');
        self.op(b'b');
    }

    fn array(&mut self, a: &NdArray, depth: usize) -> Result<()> {
        if a.len() != a.shape.iter().product::<usize>() {
            return Err(Error::Array(format!(
                "array of shape {:?} holds {} elements",
                a.shape,
                a.len()
            )));
        }
        self.global("numpy.core.multiarray", "_reconstruct");
        self.global("numpy", "ndarray");
        self.int(0);
        self.op(0x85); // TUPLE1
        self.bytes(b"b");
        self.op(0x87);
        self.op(b'R');
        self.op(b'(');
        self.int(1);
        self.op(b'(');
        for &d in &a.shape {
            self.int(d as i64);
        }
        self.op(b't');
        self.dtype(a.dtype());
        self.op(0x89); // C order
        match &a.data {
            ArrayData::Object(items) => self.list(items, depth)?,
            numeric => {
                let raw = numeric.to_le_bytes().unwrap_or_default();
                self.bytes(&raw);
            }
        }
        self.op(b't');
        self.op(b'b');
        Ok(())
    }

    fn list(&mut self, items: &[Value], depth: usize) -> Result<()> {
        self.op(b']');
        if !items.is_empty() {
            self.op(b'(');
            for v in items {
                self.value(v, depth + 1)?;
            }
            self.op(b'e');
        }
        Ok(())
    }

    fn value(&mut self, v: &Value, depth: usize) -> Result<()> {
        if depth > super::MAX_DEPTH {
            return Err(Error::Format("value nested too deeply to pickle".into()));
        }
        match v {
            Value::None => self.op(b'N'),
            Value::Bool(true) => self.op(0x88),
            Value::Bool(false) => self.op(0x89),
            Value::Int(i) => self.int(*i),
            Value::BigInt(b) => self.long1(b),
            Value::Float(x) => {
                self.op(b'G');
                self.out.extend_from_slice(&x.to_be_bytes());
            }
            Value::Str(s) => self.unicode(s),
            Value::Bytes(b) => self.bytes(b),
            Value::List(items) => self.list(items, depth)?,
            Value::Tuple(items) => {
                self.op(b'(');
                for x in items {
                    self.value(x, depth + 1)?;
                }
                self.op(b't');
            }
            Value::Set(items) => {
                self.global("__builtin__", "set");
                self.list(items, depth)?;
                self.op(0x85);
                self.op(b'R');
            }
            Value::Dict(items) => {
                self.op(b'}');
                if !items.is_empty() {
                    self.op(b'(');
                    for (k, x) in items {
                        self.value(k, depth + 1)?;
                        self.value(x, depth + 1)?;
                    }
                    self.op(b'u');
                }
            }
            Value::Array(a) => self.array(a, depth)?,
            other => {
                return Err(Error::Format(format!("cannot pickle a {} value", other.kind())));
            }
        }
        Ok(())
    }
}

/// Pickles `value` (protocol 2). Supported: None, bool, int, float, str, bytes, list, tuple,
/// set, dict and numpy arrays (numeric and object); sparse matrices, generic objects and class
/// references are refused with an error.
pub fn dumps(value: &Value) -> Result<Vec<u8>> {
    let mut w = Writer { out: vec![0x80, 2] };
    w.value(value, 0)?;
    w.op(b'.');
    Ok(w.out)
}

/// Pickles a `dict` of `str` → numpy array, as BEHAVE's fit files (`person_fit.pkl`:
/// `pose`, `betas`, `trans`; `<cat>_fit.pkl`: `angle`, `trans`).
/// Errors only for object arrays holding unpicklable values.
pub fn dump_arrays(items: &[(&str, &NdArray)]) -> Result<Vec<u8>> {
    let mut w = Writer { out: vec![0x80, 2] };
    w.op(b'}');
    if !items.is_empty() {
        w.op(b'(');
        for (k, a) in items {
            w.unicode(k);
            w.array(a, 1)?;
        }
        w.op(b'u');
    }
    w.op(b'.');
    Ok(w.out)
}
