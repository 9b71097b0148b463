//! [`NdArray`]: an n-dimensional numpy array held in C (row-major) order, with its element type.

use crate::error::{Error, Result};
use crate::value::Value;

/// Element type of an [`NdArray`] (numpy's `dtype` kinds this crate reads and writes).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum DType {
    /// `bool` (`|b1`).
    Bool,
    /// `int8` (`|i1`).
    I8,
    /// `int16` (`<i2`).
    I16,
    /// `int32` (`<i4`).
    I32,
    /// `int64` (`<i8`).
    I64,
    /// `uint8` (`|u1`).
    U8,
    /// `uint16` (`<u2`).
    U16,
    /// `uint32` (`<u4`).
    U32,
    /// `uint64` (`<u8`).
    U64,
    /// `float32` (`<f4`).
    F32,
    /// `float64` (`<f8`).
    F64,
    /// Python objects (`|O`), each element a [`Value`].
    Object,
}

/// Byte order of a numeric payload.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) enum Endian {
    /// Little endian (`<`, also `=` and `|`: this crate runs on little-endian hosts and writes LE).
    Little,
    /// Big endian (`>`).
    Big,
}

impl DType {
    /// Size of one element in bytes (8 for object pointers, as numpy reports).
    pub fn itemsize(self) -> usize {
        match self {
            DType::Bool | DType::I8 | DType::U8 => 1,
            DType::I16 | DType::U16 => 2,
            DType::I32 | DType::U32 | DType::F32 => 4,
            DType::I64 | DType::U64 | DType::F64 | DType::Object => 8,
        }
    }

    /// numpy's little-endian type string, as written in `.npy` headers: `<f8`, `|b1`, `|O`.
    pub fn descr(self) -> &'static str {
        match self {
            DType::Bool => "|b1",
            DType::I8 => "|i1",
            DType::I16 => "<i2",
            DType::I32 => "<i4",
            DType::I64 => "<i8",
            DType::U8 => "|u1",
            DType::U16 => "<u2",
            DType::U32 => "<u4",
            DType::U64 => "<u8",
            DType::F32 => "<f4",
            DType::F64 => "<f8",
            DType::Object => "|O",
        }
    }

    /// Parses a numpy type string such as `<f8`, `>i4`, `|b1`, `?`, `f8`, `O8`, `|O`.
    /// Returns `None` for kinds this crate does not hold (complex, strings, structured, float16).
    pub(crate) fn parse(s: &str) -> Option<(DType, Endian)> {
        let (endian, rest) = match s.as_bytes().first()? {
            b'<' | b'=' | b'|' => (Endian::Little, &s[1..]),
            b'>' => (Endian::Big, &s[1..]),
            _ => (Endian::Little, s),
        };
        let dt = match rest {
            "?" | "b1" | "bool" => DType::Bool,
            "i1" | "b" | "int8" => DType::I8,
            "i2" | "h" | "int16" => DType::I16,
            "i4" | "int32" => DType::I32,
            "i8" | "int64" => DType::I64,
            "u1" | "B" | "uint8" => DType::U8,
            "u2" | "H" | "uint16" => DType::U16,
            "u4" | "uint32" => DType::U32,
            "u8" | "uint64" => DType::U64,
            "f4" | "f" | "float32" => DType::F32,
            "f8" | "d" | "float64" => DType::F64,
            "O" | "O8" | "O4" | "object" => DType::Object,
            _ => return None,
        };
        Some((dt, endian))
    }
}

/// The elements of an [`NdArray`], in C order, one variant per [`DType`].
#[derive(Debug, Clone, PartialEq)]
pub enum ArrayData {
    /// `bool` elements.
    Bool(Vec<bool>),
    /// `int8` elements.
    I8(Vec<i8>),
    /// `int16` elements.
    I16(Vec<i16>),
    /// `int32` elements.
    I32(Vec<i32>),
    /// `int64` elements.
    I64(Vec<i64>),
    /// `uint8` elements.
    U8(Vec<u8>),
    /// `uint16` elements.
    U16(Vec<u16>),
    /// `uint32` elements.
    U32(Vec<u32>),
    /// `uint64` elements.
    U64(Vec<u64>),
    /// `float32` elements.
    F32(Vec<f32>),
    /// `float64` elements.
    F64(Vec<f64>),
    /// Python objects (numpy `dtype=object`).
    Object(Vec<Value>),
}

macro_rules! each_numeric {
    ($data:expr, $v:ident => $body:expr, $obj:ident => $objbody:expr) => {
        match $data {
            ArrayData::Bool($v) => $body,
            ArrayData::I8($v) => $body,
            ArrayData::I16($v) => $body,
            ArrayData::I32($v) => $body,
            ArrayData::I64($v) => $body,
            ArrayData::U8($v) => $body,
            ArrayData::U16($v) => $body,
            ArrayData::U32($v) => $body,
            ArrayData::U64($v) => $body,
            ArrayData::F32($v) => $body,
            ArrayData::F64($v) => $body,
            ArrayData::Object($obj) => $objbody,
        }
    };
}

impl ArrayData {
    /// Number of elements.
    pub fn len(&self) -> usize {
        each_numeric!(self, v => v.len(), o => o.len())
    }

    /// True when there are no elements.
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// The element type.
    pub fn dtype(&self) -> DType {
        match self {
            ArrayData::Bool(_) => DType::Bool,
            ArrayData::I8(_) => DType::I8,
            ArrayData::I16(_) => DType::I16,
            ArrayData::I32(_) => DType::I32,
            ArrayData::I64(_) => DType::I64,
            ArrayData::U8(_) => DType::U8,
            ArrayData::U16(_) => DType::U16,
            ArrayData::U32(_) => DType::U32,
            ArrayData::U64(_) => DType::U64,
            ArrayData::F32(_) => DType::F32,
            ArrayData::F64(_) => DType::F64,
            ArrayData::Object(_) => DType::Object,
        }
    }

    /// Decodes a raw numeric payload of `n` elements (object arrays are not raw bytes).
    pub(crate) fn from_raw(dtype: DType, endian: Endian, bytes: &[u8]) -> Result<ArrayData> {
        let size = dtype.itemsize();
        if !bytes.len().is_multiple_of(size) {
            return Err(Error::Array(format!(
                "payload of {} bytes is not a multiple of the {}-byte item size",
                bytes.len(),
                size
            )));
        }
        macro_rules! decode {
            ($t:ty, $n:expr, $variant:ident) => {{
                let v: Vec<$t> = bytes
                    .chunks_exact($n)
                    .map(|c| {
                        let mut a = [0u8; $n];
                        a.copy_from_slice(c);
                        match endian {
                            Endian::Little => <$t>::from_le_bytes(a),
                            Endian::Big => <$t>::from_be_bytes(a),
                        }
                    })
                    .collect();
                ArrayData::$variant(v)
            }};
        }
        Ok(match dtype {
            DType::Bool => ArrayData::Bool(bytes.iter().map(|&b| b != 0).collect()),
            DType::I8 => ArrayData::I8(bytes.iter().map(|&b| b as i8).collect()),
            DType::U8 => ArrayData::U8(bytes.to_vec()),
            DType::I16 => decode!(i16, 2, I16),
            DType::U16 => decode!(u16, 2, U16),
            DType::I32 => decode!(i32, 4, I32),
            DType::U32 => decode!(u32, 4, U32),
            DType::I64 => decode!(i64, 8, I64),
            DType::U64 => decode!(u64, 8, U64),
            DType::F32 => decode!(f32, 4, F32),
            DType::F64 => decode!(f64, 8, F64),
            DType::Object => {
                return Err(Error::Array("object arrays have no raw byte payload".into()));
            }
        })
    }

    /// Little-endian raw bytes of a numeric payload; `None` for object arrays.
    pub fn to_le_bytes(&self) -> Option<Vec<u8>> {
        macro_rules! enc {
            ($v:expr) => {{
                let mut out =
                    Vec::with_capacity($v.len() * std::mem::size_of_val(&$v[..]) / $v.len().max(1));
                for x in $v.iter() {
                    out.extend_from_slice(&x.to_le_bytes());
                }
                out
            }};
        }
        Some(match self {
            ArrayData::Bool(v) => v.iter().map(|&b| b as u8).collect(),
            ArrayData::I8(v) => enc!(v),
            ArrayData::I16(v) => enc!(v),
            ArrayData::I32(v) => enc!(v),
            ArrayData::I64(v) => enc!(v),
            ArrayData::U8(v) => v.clone(),
            ArrayData::U16(v) => enc!(v),
            ArrayData::U32(v) => enc!(v),
            ArrayData::U64(v) => enc!(v),
            ArrayData::F32(v) => enc!(v),
            ArrayData::F64(v) => enc!(v),
            ArrayData::Object(_) => return None,
        })
    }

    /// Reorders elements stored in Fortran (column-major) order for `shape` into C order.
    pub(crate) fn fortran_to_c(self, shape: &[usize]) -> ArrayData {
        if shape.len() < 2 {
            return self;
        }
        let perm = fortran_permutation(shape);
        fn gather<T: Clone>(v: Vec<T>, perm: &[usize]) -> Vec<T> {
            perm.iter().map(|&i| v[i].clone()).collect()
        }
        each_numeric!(self, v => {
            if v.len() != perm.len() { return ArrayData::from(v); }
            ArrayData::from(gather(v, &perm))
        }, o => {
            if o.len() != perm.len() { return ArrayData::Object(o); }
            ArrayData::Object(gather(o, &perm))
        })
    }
}

/// For each C-order position, the index of that element in a Fortran-order buffer of `shape`.
fn fortran_permutation(shape: &[usize]) -> Vec<usize> {
    let n: usize = shape.iter().product();
    let mut fstrides = vec![1usize; shape.len()];
    for d in 1..shape.len() {
        fstrides[d] = fstrides[d - 1] * shape[d - 1];
    }
    let mut idx = vec![0usize; shape.len()];
    let mut out = Vec::with_capacity(n);
    for _ in 0..n {
        out.push(idx.iter().zip(&fstrides).map(|(i, s)| i * s).sum());
        for d in (0..shape.len()).rev() {
            idx[d] += 1;
            if idx[d] < shape[d] {
                break;
            }
            idx[d] = 0;
        }
    }
    out
}

macro_rules! impl_from_vec {
    ($($t:ty => $variant:ident),*) => {$(
        impl From<Vec<$t>> for ArrayData {
            fn from(v: Vec<$t>) -> ArrayData { ArrayData::$variant(v) }
        }
    )*};
}
impl_from_vec!(bool => Bool, i8 => I8, i16 => I16, i32 => I32, i64 => I64, u8 => U8, u16 => U16,
    u32 => U32, u64 => U64, f32 => F32, f64 => F64, Value => Object);

/// An n-dimensional numpy array: `shape` plus elements in C (row-major) order.
///
/// Fortran-ordered and big-endian sources are converted on load, so `data` is always C order in
/// native types. Invariant (checked by the constructors): `data.len() == shape.iter().product()`.
#[derive(Debug, Clone, PartialEq)]
pub struct NdArray {
    /// Extent of each axis; empty for a 0-d (scalar) array.
    pub shape: Vec<usize>,
    /// The elements in C order.
    pub data: ArrayData,
}

macro_rules! ctor {
    ($name:ident, $t:ty, $doc:expr) => {
        #[doc = $doc]
        pub fn $name(shape: &[usize], data: impl Into<Vec<$t>>) -> Result<NdArray> {
            NdArray::new(shape.to_vec(), ArrayData::from(data.into()))
        }
    };
}

macro_rules! convert_all {
    ($self:expr, $t:ty, $conv:expr) => {{
        let conv = $conv;
        match &$self.data {
            ArrayData::Bool(v) => v.iter().map(|&x| conv(x as u8 as f64)).collect(),
            ArrayData::I8(v) => v.iter().map(|&x| conv(x as f64)).collect(),
            ArrayData::I16(v) => v.iter().map(|&x| conv(x as f64)).collect(),
            ArrayData::I32(v) => v.iter().map(|&x| conv(x as f64)).collect(),
            ArrayData::I64(v) => v.iter().map(|&x| conv(x as f64)).collect(),
            ArrayData::U8(v) => v.iter().map(|&x| conv(x as f64)).collect(),
            ArrayData::U16(v) => v.iter().map(|&x| conv(x as f64)).collect(),
            ArrayData::U32(v) => v.iter().map(|&x| conv(x as f64)).collect(),
            ArrayData::U64(v) => v.iter().map(|&x| conv(x as f64)).collect(),
            ArrayData::F32(v) => v.iter().map(|&x| conv(x as f64)).collect(),
            ArrayData::F64(v) => v.iter().map(|&x| conv(x)).collect(),
            ArrayData::Object(_) => {
                return Err(Error::Array(
                    concat!("an object array cannot be read as ", stringify!($t)).into(),
                ));
            }
        }
    }};
}

impl NdArray {
    /// Builds an array, checking that `data` holds exactly `product(shape)` elements.
    pub fn new(shape: Vec<usize>, data: ArrayData) -> Result<NdArray> {
        let n = checked_count(&shape)?;
        if n != data.len() {
            return Err(Error::Array(format!(
                "shape {:?} needs {} elements, got {}",
                shape,
                n,
                data.len()
            )));
        }
        Ok(NdArray { shape, data })
    }

    ctor!(from_f64, f64, "A `float64` array of `shape` (C order).");
    ctor!(from_f32, f32, "A `float32` array of `shape` (C order).");
    ctor!(from_i64, i64, "An `int64` array of `shape` (C order).");
    ctor!(from_i32, i32, "An `int32` array of `shape` (C order).");
    ctor!(from_u64, u64, "A `uint64` array of `shape` (C order).");
    ctor!(from_u32, u32, "A `uint32` array of `shape` (C order).");
    ctor!(from_u16, u16, "A `uint16` array of `shape` (C order).");
    ctor!(from_u8, u8, "A `uint8` array of `shape` (C order).");
    ctor!(from_i16, i16, "An `int16` array of `shape` (C order).");
    ctor!(from_i8, i8, "An `int8` array of `shape` (C order).");
    ctor!(from_bool, bool, "A `bool` array of `shape` (C order).");
    ctor!(from_objects, Value, "An object (`dtype=object`) array of `shape` (C order).");

    /// A 0-d object array holding one value: what `np.savez(f, {dict})` stores under `arr_0`.
    pub fn object_scalar(value: Value) -> NdArray {
        NdArray { shape: Vec::new(), data: ArrayData::Object(vec![value]) }
    }

    /// Number of elements.
    pub fn len(&self) -> usize {
        self.data.len()
    }

    /// True when the array has no elements.
    pub fn is_empty(&self) -> bool {
        self.data.is_empty()
    }

    /// Number of axes.
    pub fn ndim(&self) -> usize {
        self.shape.len()
    }

    /// The element type.
    pub fn dtype(&self) -> DType {
        self.data.dtype()
    }

    /// Errors unless the shape equals `expected` exactly.
    pub fn ensure_shape(&self, expected: &[usize]) -> Result<()> {
        if self.shape == expected {
            Ok(())
        } else {
            Err(Error::Array(format!("expected shape {:?}, got {:?}", expected, self.shape)))
        }
    }

    /// The elements as `f64` (any numeric dtype; bool → 0/1). Errors for object arrays.
    pub fn to_f64(&self) -> Result<Vec<f64>> {
        Ok(convert_all!(self, f64, |x: f64| x))
    }

    /// The elements as `f32` (any numeric dtype, rounded). Errors for object arrays.
    pub fn to_f32(&self) -> Result<Vec<f32>> {
        Ok(match &self.data {
            ArrayData::F32(v) => v.clone(),
            _ => convert_all!(self, f32, |x: f64| x as f32),
        })
    }

    /// The elements as `i64`. Integer dtypes convert exactly (`uint64` above `i64::MAX` errors);
    /// float dtypes are accepted only when every element is finite and integral.
    pub fn to_i64(&self) -> Result<Vec<i64>> {
        let bad = |what: String| Err(Error::Array(format!("cannot read as int64: {what}")));
        Ok(match &self.data {
            ArrayData::Bool(v) => v.iter().map(|&x| x as i64).collect(),
            ArrayData::I8(v) => v.iter().map(|&x| x as i64).collect(),
            ArrayData::I16(v) => v.iter().map(|&x| x as i64).collect(),
            ArrayData::I32(v) => v.iter().map(|&x| x as i64).collect(),
            ArrayData::I64(v) => v.clone(),
            ArrayData::U8(v) => v.iter().map(|&x| x as i64).collect(),
            ArrayData::U16(v) => v.iter().map(|&x| x as i64).collect(),
            ArrayData::U32(v) => v.iter().map(|&x| x as i64).collect(),
            ArrayData::U64(v) => {
                let mut out = Vec::with_capacity(v.len());
                for &x in v {
                    match i64::try_from(x) {
                        Ok(y) => out.push(y),
                        Err(_) => return bad(format!("uint64 value {x} exceeds int64")),
                    }
                }
                out
            }
            ArrayData::F32(_) | ArrayData::F64(_) => {
                let f = self.to_f64()?;
                let mut out = Vec::with_capacity(f.len());
                for x in f {
                    if !x.is_finite() || x.fract() != 0.0 || x.abs() > 9.007_199_254_740_992e15 {
                        return bad(format!("float value {x} is not an exact integer"));
                    }
                    out.push(x as i64);
                }
                out
            }
            ArrayData::Object(_) => return bad("object array".into()),
        })
    }

    /// Borrows the elements when the dtype is `float64`.
    pub fn as_f64(&self) -> Option<&[f64]> {
        match &self.data {
            ArrayData::F64(v) => Some(v),
            _ => None,
        }
    }

    /// Borrows the elements when the dtype is `float32`.
    pub fn as_f32(&self) -> Option<&[f32]> {
        match &self.data {
            ArrayData::F32(v) => Some(v),
            _ => None,
        }
    }

    /// Borrows the elements of an object array.
    pub fn as_objects(&self) -> Option<&[Value]> {
        match &self.data {
            ArrayData::Object(v) => Some(v),
            _ => None,
        }
    }

    /// The single element of a 0-d (or one-element) object array, e.g. the dict `np.savez`
    /// stored under `arr_0` in BEHAVE's `<cat>_fit_contact.npz`.
    pub fn item(&self) -> Option<&Value> {
        match &self.data {
            ArrayData::Object(v) if v.len() == 1 => v.first(),
            _ => None,
        }
    }

    /// The same elements with a new shape of equal element count.
    pub fn reshape(self, shape: &[usize]) -> Result<NdArray> {
        NdArray::new(shape.to_vec(), self.data)
    }
}

/// Product of the extents, erroring on overflow.
pub(crate) fn checked_count(shape: &[usize]) -> Result<usize> {
    shape.iter().try_fold(1usize, |acc, &d| acc.checked_mul(d)).ok_or_else(|| {
        Error::Array(format!("shape {shape:?} has more elements than fit in memory"))
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn fortran_order_is_transposed_into_c_order() {
        // numpy: np.arange(6).reshape(2,3) in Fortran memory is [0,3,1,4,2,5].
        let f = ArrayData::I64(vec![0, 3, 1, 4, 2, 5]).fortran_to_c(&[2, 3]);
        assert_eq!(f, ArrayData::I64(vec![0, 1, 2, 3, 4, 5]));
        // 3-d: element (i,j,k) sits at i + 2j + 6k in Fortran memory.
        let shape = [2, 3, 4];
        let fort: Vec<i64> = (0..24)
            .map(|m| {
                let (i, j, k) = (m % 2, (m / 2) % 3, m / 6);
                (i * 12 + j * 4 + k) as i64 // the C index of that element
            })
            .collect();
        let c = ArrayData::I64(fort).fortran_to_c(&shape);
        assert_eq!(c, ArrayData::I64((0..24).collect()));
    }

    #[test]
    fn constructors_check_the_element_count() {
        assert!(NdArray::from_f64(&[2, 3], vec![0.0; 6]).is_ok());
        assert!(NdArray::from_f64(&[2, 3], vec![0.0; 5]).is_err());
        assert!(NdArray::new(vec![usize::MAX, 3], ArrayData::F64(vec![])).is_err());
    }

    #[test]
    fn conversions() {
        let a = NdArray::from_u32(&[2], vec![4294967295, 7]).unwrap();
        assert_eq!(a.to_i64().unwrap(), vec![4294967295, 7]);
        let b = NdArray::from_f64(&[2], vec![1.0, 2.5]).unwrap();
        assert!(b.to_i64().is_err());
        assert_eq!(NdArray::from_f64(&[1], vec![-3.0]).unwrap().to_i64().unwrap(), vec![-3]);
        assert!(NdArray::from_u64(&[1], vec![u64::MAX]).unwrap().to_i64().is_err());
        assert_eq!(b.to_f32().unwrap(), vec![1.0f32, 2.5]);
    }

    #[test]
    fn raw_decoding_honours_byte_order() {
        let be = ArrayData::from_raw(DType::I32, Endian::Big, &[0, 0, 1, 2]).unwrap();
        assert_eq!(be, ArrayData::I32(vec![258]));
        let le = ArrayData::from_raw(DType::I32, Endian::Little, &[2, 1, 0, 0]).unwrap();
        assert_eq!(le, ArrayData::I32(vec![258]));
        assert!(ArrayData::from_raw(DType::F64, Endian::Little, &[0; 7]).is_err());
    }
}
