//! [`Value`]: the Python object graph a pickle describes, as plain Rust data, and
//! [`CscMatrix`]: scipy sparse matrices (csc, csr, coo) in compressed-sparse-column form.

use crate::array::{ArrayData, NdArray};
use crate::error::{Error, Result};

/// A Python value read from a pickle. Containers own their elements (shared references in the
/// pickle are copied), dicts keep insertion order.
#[derive(Debug, Clone, PartialEq)]
pub enum Value {
    /// `None`.
    None,
    /// `bool` (also numpy `bool_` scalars).
    Bool(bool),
    /// `int` within the `i64` range (also numpy integer scalars).
    Int(i64),
    /// `int` outside the `i64` range: little-endian two's-complement bytes, as pickle stores them.
    BigInt(Vec<u8>),
    /// `float` (also numpy `float32`/`float64` scalars).
    Float(f64),
    /// `str`; Python-2 `str` (byte strings) are decoded as latin-1.
    Str(String),
    /// `bytes` / `bytearray`.
    Bytes(Vec<u8>),
    /// `list`.
    List(Vec<Value>),
    /// `tuple`.
    Tuple(Vec<Value>),
    /// `dict` / `collections.OrderedDict`, in insertion order.
    Dict(Vec<(Value, Value)>),
    /// `set` / `frozenset`.
    Set(Vec<Value>),
    /// A numpy `ndarray`.
    Array(NdArray),
    /// A scipy sparse matrix (`csc_matrix`, `csr_matrix`, `coo_matrix`).
    Sparse(CscMatrix),
    /// An allow-listed class instance kept generic (e.g. a chumpy `Select`, a `numpy.dtype`):
    /// its fully qualified class name and its `__setstate__` state.
    Object {
        /// `module.name` of the class.
        class: String,
        /// The state given to `BUILD` (usually a dict), or `None`.
        state: Box<Value>,
    },
    /// A bare reference to an allow-listed class or function that was never called.
    Class(String),
}

impl Value {
    /// Short name of the kind, for error messages (`"dict"`, `"ndarray"`, ...).
    pub fn kind(&self) -> &'static str {
        match self {
            Value::None => "None",
            Value::Bool(_) => "bool",
            Value::Int(_) | Value::BigInt(_) => "int",
            Value::Float(_) => "float",
            Value::Str(_) => "str",
            Value::Bytes(_) => "bytes",
            Value::List(_) => "list",
            Value::Tuple(_) => "tuple",
            Value::Dict(_) => "dict",
            Value::Set(_) => "set",
            Value::Array(_) => "ndarray",
            Value::Sparse(_) => "sparse matrix",
            Value::Object { .. } => "object",
            Value::Class(_) => "class",
        }
    }

    /// For a dict: the value under the string key `key` (str keys, or bytes keys equal to its
    /// UTF-8). `None` for missing keys and non-dicts.
    pub fn get(&self, key: &str) -> Option<&Value> {
        match self {
            Value::Dict(items) => items.iter().find_map(|(k, v)| match k {
                Value::Str(s) if s == key => Some(v),
                Value::Bytes(b) if b == key.as_bytes() => Some(v),
                _ => None,
            }),
            _ => None,
        }
    }

    /// Like [`Value::get`] but a missing key (or a non-dict) is an error naming the key.
    pub fn require(&self, key: &str) -> Result<&Value> {
        match self {
            Value::Dict(_) => {
                self.get(key).ok_or_else(|| Error::Format(format!("missing key `{key}`")))
            }
            other => Err(Error::Format(format!(
                "expected a dict holding `{key}`, found a {}",
                other.kind()
            ))),
        }
    }

    /// The string keys of a dict, in order (non-string keys are skipped).
    pub fn keys(&self) -> Vec<&str> {
        match self {
            Value::Dict(items) => items
                .iter()
                .filter_map(|(k, _)| match k {
                    Value::Str(s) => Some(s.as_str()),
                    Value::Bytes(b) => std::str::from_utf8(b).ok(),
                    _ => None,
                })
                .collect(),
            _ => Vec::new(),
        }
    }

    /// The items of a dict.
    pub fn as_dict(&self) -> Option<&[(Value, Value)]> {
        match self {
            Value::Dict(items) => Some(items),
            _ => None,
        }
    }

    /// The elements of a list, tuple or set.
    pub fn as_list(&self) -> Option<&[Value]> {
        match self {
            Value::List(v) | Value::Tuple(v) | Value::Set(v) => Some(v),
            _ => None,
        }
    }

    /// The array, when this is one.
    pub fn as_array(&self) -> Option<&NdArray> {
        match self {
            Value::Array(a) => Some(a),
            _ => None,
        }
    }

    /// The string, when this is a `str`.
    pub fn as_str(&self) -> Option<&str> {
        match self {
            Value::Str(s) => Some(s),
            _ => None,
        }
    }

    /// The bytes, when this is `bytes`.
    pub fn as_bytes(&self) -> Option<&[u8]> {
        match self {
            Value::Bytes(b) => Some(b),
            _ => None,
        }
    }

    /// A number as `f64`: `float`, `int`, `bool`, or a one-element numeric array.
    pub fn as_f64(&self) -> Option<f64> {
        match self {
            Value::Float(x) => Some(*x),
            Value::Int(i) => Some(*i as f64),
            Value::Bool(b) => Some(*b as u8 as f64),
            Value::Array(a) if a.len() == 1 => a.to_f64().ok().and_then(|v| v.first().copied()),
            _ => None,
        }
    }

    /// An integer: `int`, `bool`, or a one-element integer array.
    pub fn as_i64(&self) -> Option<i64> {
        match self {
            Value::Int(i) => Some(*i),
            Value::Bool(b) => Some(*b as i64),
            Value::Array(a) if a.len() == 1 => a.to_i64().ok().and_then(|v| v.first().copied()),
            _ => None,
        }
    }

    /// Interprets the value as a numeric array: an `ndarray` (cloned), a sparse matrix
    /// (densified, `float64`), a number (0-d `float64`/`int64`), or a regular nested list/tuple of
    /// numbers (`float64`, shape from the nesting). Anything else is an error naming the kind.
    pub fn to_ndarray(&self) -> Result<NdArray> {
        match self {
            Value::Array(a) => Ok(a.clone()),
            Value::Sparse(s) => s.to_dense(),
            Value::Int(i) => Ok(NdArray { shape: vec![], data: ArrayData::I64(vec![*i]) }),
            Value::Float(x) => Ok(NdArray { shape: vec![], data: ArrayData::F64(vec![*x]) }),
            Value::List(_) | Value::Tuple(_) => {
                let mut shape = Vec::new();
                let mut probe = self;
                while let Some(items) = probe.as_list() {
                    shape.push(items.len());
                    match items.first() {
                        Some(first) => probe = first,
                        None => break,
                    }
                }
                let mut out = Vec::new();
                flatten_numbers(self, &shape, &mut out)?;
                NdArray::from_f64(&shape, out)
            }
            other => Err(Error::Format(format!("expected an array, found a {}", other.kind()))),
        }
    }
}

fn flatten_numbers(v: &Value, shape: &[usize], out: &mut Vec<f64>) -> Result<()> {
    match shape.split_first() {
        None => match v.as_f64() {
            Some(x) if !matches!(v, Value::Array(_)) => {
                out.push(x);
                Ok(())
            }
            _ => Err(Error::Format(format!(
                "nested list holds a {} where a number was expected",
                v.kind()
            ))),
        },
        Some((&n, rest)) => match v.as_list() {
            Some(items) if items.len() == n => {
                items.iter().try_for_each(|item| flatten_numbers(item, rest, out))
            }
            _ => Err(Error::Format("nested list is ragged (not a regular array)".into())),
        },
    }
}

/// Storage format a scipy sparse matrix was pickled in.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum SparseFormat {
    /// `csc_matrix` / `csc_array`.
    Csc,
    /// `csr_matrix` / `csr_array`.
    Csr,
    /// `coo_matrix` / `coo_array`.
    Coo,
}

/// A sparse matrix in compressed-sparse-column form (values converted to `f64`), whatever scipy
/// format it was stored in. Column `c` holds rows `row_idx[col_ptr[c]..col_ptr[c+1]]`.
/// Duplicate entries (allowed by scipy) are kept and summed by [`CscMatrix::to_dense`].
#[derive(Debug, Clone, PartialEq)]
pub struct CscMatrix {
    /// Number of rows.
    pub nrows: usize,
    /// Number of columns.
    pub ncols: usize,
    /// Column start offsets, `ncols + 1` entries, non-decreasing, last = number of stored entries.
    pub col_ptr: Vec<usize>,
    /// Row index of each stored entry.
    pub row_idx: Vec<usize>,
    /// Value of each stored entry.
    pub values: Vec<f64>,
    /// The scipy format it was read from.
    pub source: SparseFormat,
}

/// Most elements [`CscMatrix::to_dense`] will allocate (2²⁵ `f64`, 256 MiB; SMPL-X's largest
/// sparse matrix, its joint regressor, has 55 × 10,475 ≈ 0.6 million).
pub const MAX_DENSE_ELEMENTS: usize = 1 << 25;

/// Largest row or column count a sparse matrix may declare (2²⁴ ≈ 16.8 million). A declared
/// shape sizes the column offsets before any entry is read, so it is checked first: a damaged
/// `_shape` of `(24, 1e11)` would otherwise allocate 800 GB.
pub const MAX_SPARSE_DIM: usize = 1 << 24;

fn check_sparse_dims(nrows: usize, ncols: usize) -> Result<()> {
    if nrows > MAX_SPARSE_DIM || ncols > MAX_SPARSE_DIM {
        return Err(Error::Format(format!(
            "sparse matrix: declared shape ({nrows}, {ncols}) exceeds the limit of \
             {MAX_SPARSE_DIM} rows or columns (field `_shape`)"
        )));
    }
    Ok(())
}

impl CscMatrix {
    /// Builds a matrix from CSC arrays, validating offsets and indices.
    pub fn new(
        nrows: usize,
        ncols: usize,
        col_ptr: Vec<usize>,
        row_idx: Vec<usize>,
        values: Vec<f64>,
    ) -> Result<CscMatrix> {
        let bad = |m: String| Err(Error::Format(format!("sparse matrix: {m}")));
        check_sparse_dims(nrows, ncols)?;
        if col_ptr.len() != ncols + 1 {
            return bad(format!("indptr has {} entries for {} columns", col_ptr.len(), ncols));
        }
        if row_idx.len() != values.len() {
            return bad(format!("{} indices but {} values", row_idx.len(), values.len()));
        }
        if col_ptr[0] != 0 || col_ptr.windows(2).any(|w| w[0] > w[1]) {
            return bad("indptr is not non-decreasing from 0".into());
        }
        if col_ptr[ncols] != values.len() {
            return bad(format!("indptr ends at {} but {} values", col_ptr[ncols], values.len()));
        }
        if let Some(r) = row_idx.iter().find(|&&r| r >= nrows) {
            return bad(format!("row index {r} out of range for {nrows} rows"));
        }
        Ok(CscMatrix { nrows, ncols, col_ptr, row_idx, values, source: SparseFormat::Csc })
    }

    /// Builds a matrix from (row, col, value) triplets (COO); duplicates are kept.
    pub fn from_triplets(
        nrows: usize,
        ncols: usize,
        rows: &[usize],
        cols: &[usize],
        vals: &[f64],
    ) -> Result<CscMatrix> {
        check_sparse_dims(nrows, ncols)?;
        if rows.len() != cols.len() || rows.len() != vals.len() {
            return Err(Error::Format(format!(
                "sparse matrix: {} rows, {} cols, {} values in triplets",
                rows.len(),
                cols.len(),
                vals.len()
            )));
        }
        if let Some(c) = cols.iter().find(|&&c| c >= ncols) {
            return Err(Error::Format(format!(
                "sparse matrix: column index {c} out of range for {ncols} columns"
            )));
        }
        let mut order: Vec<usize> = (0..rows.len()).collect();
        order.sort_by_key(|&k| (cols[k], rows[k]));
        let mut col_ptr = vec![0usize; ncols + 1];
        for &c in cols {
            col_ptr[c + 1] += 1;
        }
        for c in 0..ncols {
            col_ptr[c + 1] += col_ptr[c];
        }
        let row_idx = order.iter().map(|&k| rows[k]).collect();
        let values = order.iter().map(|&k| vals[k]).collect();
        CscMatrix::new(nrows, ncols, col_ptr, row_idx, values)
    }

    /// Number of stored entries.
    pub fn nnz(&self) -> usize {
        self.values.len()
    }

    /// The stored entries as (row, col, value).
    pub fn triplets(&self) -> impl Iterator<Item = (usize, usize, f64)> + '_ {
        (0..self.ncols).flat_map(move |c| {
            (self.col_ptr[c]..self.col_ptr[c + 1])
                .map(move |k| (self.row_idx[k], c, self.values[k]))
        })
    }

    /// The dense `float64` matrix, shape `[nrows, ncols]`, C order, duplicates summed.
    /// Errors when it would exceed [`MAX_DENSE_ELEMENTS`].
    pub fn to_dense(&self) -> Result<NdArray> {
        let n =
            self.nrows.checked_mul(self.ncols).filter(|&n| n <= MAX_DENSE_ELEMENTS).ok_or_else(
                || {
                    Error::Array(format!(
                        "sparse matrix {}x{} is too large to densify",
                        self.nrows, self.ncols
                    ))
                },
            )?;
        let mut out = vec![0.0; n];
        for (r, c, v) in self.triplets() {
            out[r * self.ncols + c] += v;
        }
        NdArray::from_f64(&[self.nrows, self.ncols], out)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn triplets_with_duplicates_densify_summed() {
        let m = CscMatrix::from_triplets(2, 3, &[1, 0, 1], &[2, 0, 2], &[1.0, 5.0, 2.0]).unwrap();
        assert_eq!(m.col_ptr, vec![0, 1, 1, 3]);
        let d = m.to_dense().unwrap();
        assert_eq!(d.shape, vec![2, 3]);
        assert_eq!(d.as_f64().unwrap(), &[5.0, 0.0, 0.0, 0.0, 0.0, 3.0]);
    }

    #[test]
    fn invalid_csc_is_rejected() {
        assert!(CscMatrix::new(2, 2, vec![0, 1], vec![0], vec![1.0]).is_err());
        assert!(CscMatrix::new(2, 2, vec![0, 2, 1], vec![0], vec![1.0]).is_err());
        assert!(CscMatrix::new(2, 2, vec![0, 1, 1], vec![5], vec![1.0]).is_err());
        assert!(CscMatrix::from_triplets(2, 2, &[0], &[2], &[1.0]).is_err());
        assert!(CscMatrix::new(usize::MAX / 2, 4, vec![0; 5], vec![], vec![]).is_err());
        let big = CscMatrix::new(MAX_SPARSE_DIM, MAX_SPARSE_DIM, vec![0; 1], vec![], vec![]);
        assert!(big.is_err(), "indptr length is checked against the columns");
        let wide = CscMatrix::new(MAX_SPARSE_DIM, 4, vec![0; 5], vec![], vec![]).unwrap();
        assert!(wide.to_dense().is_err(), "2^24 x 4 is over the dense limit");
        // The declared shape is refused before the column offsets are allocated.
        let e = CscMatrix::from_triplets(24, 100_000_000_000, &[0], &[0], &[1.0]).unwrap_err();
        assert!(e.to_string().contains("_shape"), "{e}");
    }

    #[test]
    fn nested_lists_become_arrays() {
        let v = Value::List(vec![
            Value::List(vec![Value::Float(1.0), Value::Int(2)]),
            Value::Tuple(vec![Value::Float(3.0), Value::Float(4.5)]),
        ]);
        let a = v.to_ndarray().unwrap();
        assert_eq!(a.shape, vec![2, 2]);
        assert_eq!(a.as_f64().unwrap(), &[1.0, 2.0, 3.0, 4.5]);
        let ragged = Value::List(vec![Value::List(vec![Value::Float(1.0)]), Value::List(vec![])]);
        assert!(ragged.to_ndarray().is_err());
        assert!(Value::Str("x".into()).to_ndarray().is_err());
    }

    #[test]
    fn dict_access() {
        let d = Value::Dict(vec![
            (Value::Str("pose".into()), Value::Int(1)),
            (Value::Bytes(b"trans".to_vec()), Value::Int(2)),
        ]);
        assert_eq!(d.get("pose"), Some(&Value::Int(1)));
        assert_eq!(d.get("trans"), Some(&Value::Int(2)));
        assert!(d.get("betas").is_none());
        assert!(d.require("betas").unwrap_err().to_string().contains("betas"));
        assert_eq!(d.keys(), vec!["pose", "trans"]);
    }
}
