//! Turns the machine's object graph into a [`Value`] tree, resolving numpy, scipy and chumpy
//! objects, with limits on depth, cycles and shared-reference blow-up.

use std::collections::HashMap;

use super::globals::Global;
use super::text;
use super::vm::{H, Obj};
use super::{MAX_DEPTH, MAX_OBJECTS};
use crate::array::{ArrayData, NdArray};
use crate::error::{Error, Result};
use crate::value::{CscMatrix, SparseFormat, Value};

struct Converter<'a> {
    arena: &'a [Obj],
    /// Arrays referenced exactly once, moved out of the arena (no copy); their arena slot holds
    /// [`Obj::Moved`].
    moved: HashMap<H, NdArray>,
    visiting: Vec<bool>,
    /// Remaining output budget (node count plus array bytes / 8).
    budget: u64,
    /// Remaining number of output nodes ([`super::MAX_OBJECTS`] at most), so a tree of many
    /// small values cannot exhaust memory even when the byte budget allows it.
    nodes: usize,
}

/// Converts the object `root`; `input_len` sizes the budget against shared-reference bombs.
pub(super) fn to_value(arena: &mut [Obj], root: H, input_len: usize) -> Result<Value> {
    let owned = uniquely_owned_arrays(arena, root);
    let mut moved = HashMap::new();
    for h in owned {
        if let Obj::Array(a) = std::mem::replace(&mut arena[h], Obj::Moved) {
            moved.insert(h, a);
        }
    }
    let mut c = Converter {
        arena,
        moved,
        visiting: vec![false; arena.len()],
        budget: 16 * input_len as u64 + (1 << 20),
        nodes: super::MAX_OBJECTS,
    };
    c.value(root, 0)
}

fn fail(msg: impl Into<String>) -> Error {
    Error::Pickle { offset: 0, msg: msg.into() }.context("while building the result")
}

impl<'a> Converter<'a> {
    fn charge(&mut self, units: u64) -> Result<()> {
        self.budget = self.budget.checked_sub(units).ok_or_else(|| {
            fail("shared references expand to far more data than the pickle holds")
        })?;
        Ok(())
    }

    fn value(&mut self, h: H, depth: usize) -> Result<Value> {
        if depth > MAX_DEPTH {
            return Err(fail(format!("nesting deeper than {MAX_DEPTH} levels")));
        }
        if self.visiting[h] {
            return Err(fail("recursive (self-referencing) structure"));
        }
        self.charge(1)?;
        self.nodes = self.nodes.checked_sub(1).ok_or_else(|| {
            fail(format!("more than {} values: too large for a model or fit file", MAX_OBJECTS))
        })?;
        self.visiting[h] = true;
        let out = self.value_inner(h, depth);
        self.visiting[h] = false;
        out
    }

    fn list(&mut self, items: &[H], depth: usize) -> Result<Vec<Value>> {
        items.iter().map(|&i| self.value(i, depth + 1)).collect()
    }

    fn value_inner(&mut self, h: H, depth: usize) -> Result<Value> {
        Ok(match &self.arena[h] {
            Obj::Leaf(v) => {
                self.charge(leaf_units(v))?;
                v.clone()
            }
            Obj::Py2Str(b) => {
                self.charge(b.len() as u64 / 8)?;
                Value::Str(text::latin1_decode(b))
            }
            Obj::List(v) => Value::List(self.list(v, depth)?),
            Obj::Tuple(v) => Value::Tuple(self.list(v, depth)?),
            Obj::Set(v) => Value::Set(self.list(v, depth)?),
            Obj::Dict(pairs) => {
                let mut out: Vec<(Value, Value)> = Vec::with_capacity(pairs.len());
                let mut index: HashMap<String, usize> = HashMap::new();
                for &(k, v) in pairs {
                    let key = self.value(k, depth + 1)?;
                    let val = self.value(v, depth + 1)?;
                    // Later assignments to an equal key replace earlier ones, as in Python.
                    let id = match &key {
                        Value::Str(s) => Some(format!("s{s}")),
                        Value::Int(i) => Some(format!("i{i}")),
                        Value::Bytes(b) => Some(format!("b{}", text::latin1_decode(b))),
                        _ => None,
                    };
                    match id.as_ref().and_then(|id| index.get(id)) {
                        Some(&slot) => out[slot].1 = val,
                        None => {
                            if let Some(id) = id {
                                index.insert(id, out.len());
                            }
                            out.push((key, val));
                        }
                    }
                }
                Value::Dict(out)
            }
            Obj::Global(g) => Value::Class(g.qualname()),
            Obj::ArrayShell => return Err(fail("a numpy array never received its state (BUILD)")),
            Obj::Array(a) => {
                self.charge((a.len() as u64).saturating_mul(a.dtype().itemsize() as u64) / 8)?;
                Value::Array(a.clone())
            }
            Obj::Moved => match self.moved.remove(&h) {
                Some(a) => {
                    self.charge((a.len() as u64).saturating_mul(a.dtype().itemsize() as u64) / 8)?;
                    Value::Array(a)
                }
                None => return Err(fail("internal: a moved array was referenced twice")),
            },
            Obj::ObjectArray { shape, items } => {
                let vals = self.list(items, depth)?;
                Value::Array(NdArray { shape: shape.clone(), data: ArrayData::Object(vals) })
            }
            Obj::DType(d) => Value::Object {
                class: "numpy.dtype".into(),
                state: Box::new(Value::Str(match d.parsed {
                    Some((dt, _)) => dt.descr().to_string(),
                    None => d.typestr.clone(),
                })),
            },
            Obj::Instance { class, state } => {
                let state = match state {
                    Some(s) => self.value(*s, depth + 1)?,
                    None => Value::None,
                };
                self.instance(class, state)?
            }
        })
    }

    fn instance(&mut self, class: &Global, state: Value) -> Result<Value> {
        match class {
            Global::Chumpy(name) if name == "chumpy.ch.Ch" => match state.get("x") {
                Some(x) => Ok(x.clone()),
                None => Err(fail("chumpy.ch.Ch object without its `x` array")),
            },
            Global::Sparse(fmt, name) => {
                sparse_from_state(*fmt, &state).map(Value::Sparse).map_err(|e| e.context(name))
            }
            other => Ok(Value::Object { class: other.qualname(), state: Box::new(state) }),
        }
    }
}

/// Arrays reachable from `root` through exactly one path (every object on the way referenced
/// once): these are converted by moving instead of copying.
fn uniquely_owned_arrays(arena: &[Obj], root: H) -> Vec<H> {
    const NONE: usize = usize::MAX;
    let n = arena.len();
    let mut refs = vec![0u32; n];
    let mut parent = vec![NONE; n];
    refs[root] = 1;
    for (p, obj) in arena.iter().enumerate() {
        let mut add = |c: H| {
            refs[c] = refs[c].saturating_add(1);
            parent[c] = p;
        };
        match obj {
            Obj::List(v) | Obj::Tuple(v) | Obj::Set(v) => v.iter().for_each(|&c| add(c)),
            Obj::ObjectArray { items, .. } => items.iter().for_each(|&c| add(c)),
            Obj::Dict(pairs) => pairs.iter().for_each(|&(k, v)| {
                add(k);
                add(v);
            }),
            Obj::Instance { state: Some(s), .. } => add(*s),
            _ => {}
        }
    }
    // 0 = unknown, 1 = unique, 2 = shared/unreachable, 3 = on the current walk.
    let mut state = vec![0u8; n];
    let mut out = Vec::new();
    let mut path = Vec::new();
    for h in 0..n {
        if !matches!(arena[h], Obj::Array(_)) {
            continue;
        }
        let mut cur = h;
        let verdict = loop {
            match state[cur] {
                1 => break 1,
                2 | 3 => break 2,
                _ => {}
            }
            if refs[cur] != 1 {
                break 2;
            }
            if cur == root {
                break 1;
            }
            state[cur] = 3;
            path.push(cur);
            cur = parent[cur];
            if cur == NONE {
                break 2;
            }
        };
        for p in path.drain(..) {
            state[p] = verdict;
        }
        if verdict == 1 {
            state[h] = 1;
            out.push(h);
        } else {
            state[h] = 2;
        }
    }
    out
}

fn leaf_units(v: &Value) -> u64 {
    match v {
        Value::Str(s) => s.len() as u64 / 8,
        Value::Bytes(b) | Value::BigInt(b) => b.len() as u64 / 8,
        _ => 0,
    }
}

fn index_vec(state: &Value, key: &str) -> Result<Vec<usize>> {
    let a = state.require(key)?.to_ndarray().map_err(|e| e.context(format!("`{key}`")))?;
    let v = a.to_i64().map_err(|e| e.context(format!("`{key}`")))?;
    v.into_iter()
        .map(|x| usize::try_from(x).map_err(|_| fail(format!("`{key}` holds negative index {x}"))))
        .collect()
}

/// Builds a [`CscMatrix`] from scipy's pickled `__dict__` (`_shape`, `data`, `indices`, `indptr`
/// for csc/csr; `row`, `col` or `coords` for coo).
fn sparse_from_state(fmt: SparseFormat, state: &Value) -> Result<CscMatrix> {
    let shape = state
        .get("_shape")
        .or_else(|| state.get("shape"))
        .ok_or_else(|| Error::Format("missing key `_shape`".into()))?;
    let dims: Vec<usize> = match shape.as_list() {
        Some([r, c]) => [r, c]
            .iter()
            .map(|v| v.as_i64().and_then(|x| usize::try_from(x).ok()))
            .collect::<Option<_>>()
            .ok_or_else(|| Error::Format("`_shape` holds non-integers".into()))?,
        _ => return Err(Error::Format("`_shape` is not a pair".into())),
    };
    let (nrows, ncols) = (dims[0], dims[1]);
    let values = state.require("data")?.to_ndarray()?.to_f64().map_err(|e| e.context("`data`"))?;
    let mut m = match fmt {
        SparseFormat::Csc => CscMatrix::new(
            nrows,
            ncols,
            index_vec(state, "indptr")?,
            index_vec(state, "indices")?,
            values,
        )?,
        SparseFormat::Csr => {
            // CSR of A is CSC of Aᵀ: expand rows and rebuild by columns.
            let indptr = index_vec(state, "indptr")?;
            let cols = index_vec(state, "indices")?;
            if indptr.len() != nrows + 1
                || indptr.windows(2).any(|w| w[0] > w[1])
                || indptr.last() != Some(&cols.len())
            {
                return Err(Error::Format("csr `indptr` is inconsistent".into()));
            }
            let mut rows = Vec::with_capacity(cols.len());
            for r in 0..nrows {
                rows.extend(std::iter::repeat_n(r, indptr[r + 1] - indptr[r]));
            }
            CscMatrix::from_triplets(nrows, ncols, &rows, &cols, &values)?
        }
        SparseFormat::Coo => {
            let (rows, cols) = match state.get("coords") {
                Some(coords) => match coords.as_list() {
                    Some([r, c]) => {
                        let wrap =
                            |v: &Value| Value::Dict(vec![(Value::Str("k".into()), v.clone())]);
                        (index_vec(&wrap(r), "k")?, index_vec(&wrap(c), "k")?)
                    }
                    _ => return Err(Error::Format("coo `coords` is not a (row, col) pair".into())),
                },
                None => (index_vec(state, "row")?, index_vec(state, "col")?),
            };
            if let Some(r) = rows.iter().find(|&&r| r >= nrows) {
                return Err(Error::Format(format!("coo row {r} out of range for {nrows} rows")));
            }
            CscMatrix::from_triplets(nrows, ncols, &rows, &cols, &values)?
        }
    };
    m.source = fmt;
    Ok(m)
}
