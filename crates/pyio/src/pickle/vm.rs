//! The pickle virtual machine: opcode decoding, the stack, marks and the memo.
//!
//! Objects live in an arena and the stack/memo hold handles into it, so in-place mutation
//! (`SETITEMS`, `APPENDS`, `BUILD`) is seen through every memo reference, as in Python. The arena
//! graph is turned into a [`Value`] tree at `STOP` (see `convert.rs`).

use std::borrow::Cow;
use std::collections::HashMap;

use super::globals::Global;
use super::text;
use crate::array::{DType, Endian, NdArray};
use crate::error::{Error, Result};
use crate::value::Value;

/// Handle of an object in the arena.
pub(super) type H = usize;

/// A numpy dtype object under construction.
#[derive(Debug, Clone)]
pub(super) struct DTypeObj {
    /// The type string given to `numpy.dtype(...)`, e.g. `f8`.
    pub typestr: String,
    /// The parsed kind and byte order (`None` for kinds this crate does not hold).
    pub parsed: Option<(DType, Endian)>,
}

/// An object in the arena.
#[derive(Debug, Clone)]
pub(super) enum Obj {
    /// An immutable scalar or string.
    Leaf(Value),
    /// A Python-2 `str` (bytes; shown as latin-1 text, used as bytes where bytes are expected).
    Py2Str(Vec<u8>),
    List(Vec<H>),
    Tuple(Vec<H>),
    Dict(Vec<(H, H)>),
    Set(Vec<H>),
    /// An allow-listed global (class or function), not yet called.
    Global(Global),
    /// The result of `numpy...._reconstruct` before `BUILD` gives it shape, dtype and data.
    ArrayShell,
    Array(NdArray),
    /// An object array (elements kept as handles until the end).
    ObjectArray {
        shape: Vec<usize>,
        items: Vec<H>,
    },
    DType(DTypeObj),
    /// An array moved out of the arena by the final conversion (referenced only once).
    Moved,
    /// An instance of an allow-listed class created by `copyreg._reconstructor` or `NEWOBJ`.
    Instance {
        class: Global,
        state: Option<H>,
    },
}

pub(super) struct Machine<'a> {
    data: &'a [u8],
    pos: usize,
    /// Offset of the opcode being executed (for errors).
    pub op_start: usize,
    pub arena: Vec<Obj>,
    stack: Vec<H>,
    marks: Vec<usize>,
    memo: HashMap<u64, H>,
    /// Set when [`Machine::alloc`] hit [`super::MAX_OBJECTS`].
    overflow: bool,
}

/// Runs the machine over `data` and converts the result.
pub(super) fn run(data: &[u8]) -> Result<Value> {
    let mut m = Machine {
        data,
        pos: 0,
        op_start: 0,
        arena: Vec::new(),
        stack: Vec::new(),
        marks: Vec::new(),
        memo: HashMap::new(),
        overflow: false,
    };
    let root = m.execute()?;
    super::convert::to_value(&mut m.arena, root, data.len())
}

impl<'a> Machine<'a> {
    /// A pickle error at the current opcode.
    pub fn err(&self, msg: impl Into<String>) -> Error {
        Error::Pickle { offset: self.op_start, msg: msg.into() }
    }

    fn take(&mut self, n: usize) -> Result<&'a [u8]> {
        let end = self.pos.checked_add(n).filter(|&e| e <= self.data.len()).ok_or_else(|| {
            self.err(format!("truncated: needs {} bytes, {} left", n, self.data.len() - self.pos))
        })?;
        let s = &self.data[self.pos..end];
        self.pos = end;
        Ok(s)
    }

    fn take_arr<const N: usize>(&mut self) -> Result<[u8; N]> {
        let mut a = [0u8; N];
        a.copy_from_slice(self.take(N)?);
        Ok(a)
    }

    fn u8(&mut self) -> Result<u8> {
        Ok(self.take_arr::<1>()?[0])
    }

    fn u32_len(&mut self) -> Result<usize> {
        Ok(u32::from_le_bytes(self.take_arr()?) as usize)
    }

    fn u64_len(&mut self) -> Result<usize> {
        let n = u64::from_le_bytes(self.take_arr()?);
        usize::try_from(n).map_err(|_| self.err(format!("length {n} too large")))
    }

    /// A text line (protocol 0), without its trailing `\n`.
    fn line(&mut self) -> Result<&'a [u8]> {
        let rest = &self.data[self.pos..];
        let n = rest
            .iter()
            .position(|&b| b == b'\n')
            .ok_or_else(|| self.err("truncated: unterminated text line"))?;
        self.pos += n + 1;
        Ok(&rest[..n])
    }

    fn line_str(&mut self) -> Result<&'a str> {
        let l = self.line()?;
        std::str::from_utf8(l).map_err(|_| self.err("text line is not UTF-8"))
    }

    /// Adds an object to the arena. Past [`super::MAX_OBJECTS`] objects the slot is not stored
    /// and the run stops at the next opcode (see `execute`), so memory stays bounded.
    pub fn alloc(&mut self, obj: Obj) -> H {
        if self.arena.len() >= super::MAX_OBJECTS {
            self.overflow = true;
            // Handle 0 exists (the limit is > 0); the result is discarded with the error.
            return 0;
        }
        self.arena.push(obj);
        self.arena.len() - 1
    }

    fn push(&mut self, obj: Obj) {
        let h = self.alloc(obj);
        self.stack.push(h);
    }

    fn floor(&self) -> usize {
        self.marks.last().copied().unwrap_or(0)
    }

    fn pop(&mut self) -> Result<H> {
        if self.stack.len() <= self.floor() {
            return Err(self.err("stack underflow"));
        }
        self.stack.pop().ok_or_else(|| self.err("stack underflow"))
    }

    fn top(&self) -> Result<H> {
        if self.stack.len() <= self.floor() {
            return Err(self.err("stack underflow (empty)"));
        }
        self.stack.last().copied().ok_or_else(|| self.err("stack underflow"))
    }

    /// Pops everything above the most recent MARK, and the mark.
    fn pop_mark(&mut self) -> Result<Vec<H>> {
        let mark = self.marks.pop().ok_or_else(|| self.err("no MARK on the stack"))?;
        if mark > self.stack.len() {
            return Err(self.err("corrupt MARK"));
        }
        Ok(self.stack.split_off(mark))
    }

    fn memo_get(&mut self, key: u64) -> Result<()> {
        let h = *self.memo.get(&key).ok_or_else(|| self.err(format!("memo key {key} unset")))?;
        self.stack.push(h);
        Ok(())
    }

    fn memo_put(&mut self, key: u64) -> Result<()> {
        let h = self.top()?;
        self.memo.insert(key, h);
        Ok(())
    }

    /// Text of a str-like object (py3 `str` or py2 `str` as latin-1).
    pub fn text_of(&self, h: H) -> Option<String> {
        match &self.arena[h] {
            Obj::Leaf(Value::Str(s)) => Some(s.clone()),
            Obj::Py2Str(b) => Some(text::latin1_decode(b)),
            _ => None,
        }
    }

    /// Text of a str-like object, borrowed when possible (for large `_codecs.encode` payloads).
    pub fn str_ref(&self, h: H) -> Option<Cow<'_, str>> {
        match &self.arena[h] {
            Obj::Leaf(Value::Str(s)) => Some(Cow::Borrowed(s.as_str())),
            Obj::Py2Str(b) => Some(Cow::Owned(text::latin1_decode(b))),
            _ => None,
        }
    }

    /// Bytes of a bytes-like object: `bytes`, py2 `str`, or a `str` whose characters are all
    /// below U+0100 (a payload unpickled as latin-1 text). Borrowed when possible.
    pub fn bytes_of(&self, h: H) -> Option<Cow<'_, [u8]>> {
        match &self.arena[h] {
            Obj::Leaf(Value::Bytes(b)) | Obj::Py2Str(b) => Some(Cow::Borrowed(b.as_slice())),
            Obj::Leaf(Value::Str(s)) => text::latin1_encode(s).map(Cow::Owned),
            _ => None,
        }
    }

    /// Integer value of an `int`/`bool` object.
    pub fn int_of(&self, h: H) -> Option<i64> {
        match &self.arena[h] {
            Obj::Leaf(Value::Int(i)) => Some(*i),
            Obj::Leaf(Value::Bool(b)) => Some(*b as i64),
            _ => None,
        }
    }

    /// Elements of a tuple or list.
    pub fn items_of(&self, h: H) -> Option<Vec<H>> {
        match &self.arena[h] {
            Obj::Tuple(v) | Obj::List(v) => Some(v.clone()),
            _ => None,
        }
    }

    fn execute(&mut self) -> Result<H> {
        loop {
            if self.overflow {
                return Err(self.err(format!(
                    "more than {} objects: too large for a model or fit file",
                    super::MAX_OBJECTS
                )));
            }
            if self.stack.len() > super::MAX_OBJECTS || self.memo.len() > super::MAX_OBJECTS {
                return Err(self.err(format!(
                    "stack or memo beyond {} entries: too large for a model or fit file",
                    super::MAX_OBJECTS
                )));
            }
            self.op_start = self.pos;
            let op = self.u8()?;
            match op {
                b'.' => {
                    // STOP
                    let h = self.pop()?;
                    return Ok(h);
                }
                0x80 => {
                    let proto = self.u8()?;
                    if proto > 5 {
                        return Err(self.err(format!("unsupported pickle protocol {proto}")));
                    }
                }
                0x95 => {
                    // FRAME: a length hint only.
                    self.take(8)?;
                }
                b'(' => self.marks.push(self.stack.len()),
                b'0' => {
                    // POP: like CPython, an empty segment above a MARK pops the mark.
                    if self.stack.len() == self.floor() && !self.marks.is_empty() {
                        self.marks.pop();
                    } else {
                        self.pop()?;
                    }
                }
                b'1' => {
                    self.pop_mark()?;
                }
                b'2' => {
                    let h = self.top()?;
                    self.stack.push(h);
                }
                // --- scalars ---
                b'N' => self.push(Obj::Leaf(Value::None)),
                0x88 => self.push(Obj::Leaf(Value::Bool(true))),
                0x89 => self.push(Obj::Leaf(Value::Bool(false))),
                b'J' => {
                    let v = i32::from_le_bytes(self.take_arr()?);
                    self.push(Obj::Leaf(Value::Int(v as i64)));
                }
                b'K' => {
                    let v = self.u8()?;
                    self.push(Obj::Leaf(Value::Int(v as i64)));
                }
                b'M' => {
                    let v = u16::from_le_bytes(self.take_arr()?);
                    self.push(Obj::Leaf(Value::Int(v as i64)));
                }
                0x8a => {
                    let n = self.u8()? as usize;
                    let b = self.take(n)?;
                    self.push(Obj::Leaf(text::long_from_le(b)));
                }
                0x8b => {
                    let n = i32::from_le_bytes(self.take_arr()?);
                    if n < 0 {
                        return Err(self.err("LONG4 with negative length"));
                    }
                    let b = self.take(n as usize)?;
                    self.push(Obj::Leaf(text::long_from_le(b)));
                }
                b'G' => {
                    let v = f64::from_be_bytes(self.take_arr()?);
                    self.push(Obj::Leaf(Value::Float(v)));
                }
                b'I' => {
                    let l = self.line_str()?;
                    let v = match l.trim() {
                        "00" => Value::Bool(false),
                        "01" => Value::Bool(true),
                        s => {
                            text::parse_int(s).ok_or_else(|| self.err(format!("bad INT `{s}`")))?
                        }
                    };
                    self.push(Obj::Leaf(v));
                }
                b'L' => {
                    let l = self.line_str()?;
                    let s = l.trim().trim_end_matches('L');
                    let v =
                        text::parse_int(s).ok_or_else(|| self.err(format!("bad LONG `{l}`")))?;
                    self.push(Obj::Leaf(v));
                }
                b'F' => {
                    let l = self.line_str()?;
                    let v: f64 =
                        l.trim().parse().map_err(|_| self.err(format!("bad FLOAT `{l}`")))?;
                    self.push(Obj::Leaf(Value::Float(v)));
                }
                // --- strings and bytes ---
                b'S' => {
                    let l = self.line()?;
                    let b = text::unquote_py2(l).ok_or_else(|| self.err("bad STRING literal"))?;
                    self.push(Obj::Py2Str(b));
                }
                b'T' => {
                    let n = i32::from_le_bytes(self.take_arr()?);
                    if n < 0 {
                        return Err(self.err("BINSTRING with negative length"));
                    }
                    let b = self.take(n as usize)?.to_vec();
                    self.push(Obj::Py2Str(b));
                }
                b'U' => {
                    let n = self.u8()? as usize;
                    let b = self.take(n)?.to_vec();
                    self.push(Obj::Py2Str(b));
                }
                b'V' => {
                    let l = self.line()?;
                    let s = text::raw_unicode_escape(l)
                        .ok_or_else(|| self.err("bad raw-unicode-escape UNICODE"))?;
                    self.push(Obj::Leaf(Value::Str(s)));
                }
                b'X' | 0x8c | 0x8d => {
                    let n = match op {
                        b'X' => self.u32_len()?,
                        0x8c => self.u8()? as usize,
                        _ => self.u64_len()?,
                    };
                    let b = self.take(n)?;
                    let s = String::from_utf8(b.to_vec())
                        .map_err(|_| self.err("unicode string is not valid UTF-8"))?;
                    self.push(Obj::Leaf(Value::Str(s)));
                }
                b'B' | b'C' | 0x8e | 0x96 => {
                    let n = match op {
                        b'B' => self.u32_len()?,
                        b'C' => self.u8()? as usize,
                        _ => self.u64_len()?,
                    };
                    let b = self.take(n)?.to_vec();
                    self.push(Obj::Leaf(Value::Bytes(b)));
                }
                0x97 | 0x98 => {
                    return Err(self.err(
                        "out-of-band buffers (NEXT_BUFFER/READONLY_BUFFER) are not supported; \
                         re-save the pickle without buffer_callback",
                    ));
                }
                b'P' | b'Q' => {
                    return Err(self.err("persistent ids (PERSID/BINPERSID) are not supported"));
                }
                0x82..=0x84 => {
                    return Err(
                        self.err("extension registry codes (EXT1/EXT2/EXT4) are not supported")
                    );
                }
                // --- containers ---
                b')' => self.push(Obj::Tuple(Vec::new())),
                b't' => {
                    let items = self.pop_mark()?;
                    self.push(Obj::Tuple(items));
                }
                0x85..=0x87 => {
                    let n = (op - 0x84) as usize;
                    let mut items = Vec::with_capacity(n);
                    for _ in 0..n {
                        items.push(self.pop()?);
                    }
                    items.reverse();
                    self.push(Obj::Tuple(items));
                }
                b']' => self.push(Obj::List(Vec::new())),
                b'l' => {
                    let items = self.pop_mark()?;
                    self.push(Obj::List(items));
                }
                b'}' => self.push(Obj::Dict(Vec::new())),
                b'd' => {
                    let items = self.pop_mark()?;
                    let pairs = self.pairs(items)?;
                    self.push(Obj::Dict(pairs));
                }
                0x8f => self.push(Obj::Set(Vec::new())),
                b'a' => {
                    let v = self.pop()?;
                    let l = self.top()?;
                    self.extend_list(l, vec![v])?;
                }
                b'e' => {
                    let items = self.pop_mark()?;
                    let l = self.top()?;
                    self.extend_list(l, items)?;
                }
                b's' => {
                    let v = self.pop()?;
                    let k = self.pop()?;
                    let d = self.top()?;
                    self.extend_dict(d, vec![(k, v)])?;
                }
                b'u' => {
                    let items = self.pop_mark()?;
                    let pairs = self.pairs(items)?;
                    let d = self.top()?;
                    self.extend_dict(d, pairs)?;
                }
                0x90 => {
                    let items = self.pop_mark()?;
                    let s = self.top()?;
                    match &mut self.arena[s] {
                        Obj::Set(v) => v.extend(items),
                        _ => return Err(self.err("ADDITEMS on a non-set")),
                    }
                }
                0x91 => {
                    let items = self.pop_mark()?;
                    self.push(Obj::Set(items));
                }
                // --- memo ---
                b'g' => {
                    let k = self.memo_key_line()?;
                    self.memo_get(k)?;
                }
                b'h' => {
                    let k = self.u8()? as u64;
                    self.memo_get(k)?;
                }
                b'j' => {
                    let k = u32::from_le_bytes(self.take_arr()?) as u64;
                    self.memo_get(k)?;
                }
                b'p' => {
                    let k = self.memo_key_line()?;
                    self.memo_put(k)?;
                }
                b'q' => {
                    let k = self.u8()? as u64;
                    self.memo_put(k)?;
                }
                b'r' => {
                    let k = u32::from_le_bytes(self.take_arr()?) as u64;
                    self.memo_put(k)?;
                }
                0x94 => {
                    let k = self.memo.len() as u64;
                    self.memo_put(k)?;
                }
                // --- globals and object construction ---
                b'c' => {
                    let module = self.line_str()?.to_string();
                    let name = self.line_str()?.to_string();
                    let g = self.resolve(&module, &name)?;
                    self.push(Obj::Global(g));
                }
                0x93 => {
                    let name_h = self.pop()?;
                    let module_h = self.pop()?;
                    let (Some(module), Some(name)) = (self.text_of(module_h), self.text_of(name_h))
                    else {
                        return Err(self.err("STACK_GLOBAL needs two strings"));
                    };
                    let g = self.resolve(&module, &name)?;
                    self.push(Obj::Global(g));
                }
                b'R' => {
                    let args = self.pop()?;
                    let f = self.pop()?;
                    let obj = self.call(f, args)?;
                    self.push(obj);
                }
                0x81 => {
                    let args = self.pop()?;
                    let cls = self.pop()?;
                    let obj = self.new_object(cls, args)?;
                    self.push(obj);
                }
                0x92 => {
                    let kwargs = self.pop()?;
                    let args = self.pop()?;
                    let cls = self.pop()?;
                    if !matches!(&self.arena[kwargs], Obj::Dict(d) if d.is_empty()) {
                        return Err(self.err("NEWOBJ_EX with keyword arguments is not supported"));
                    }
                    let obj = self.new_object(cls, args)?;
                    self.push(obj);
                }
                b'i' => {
                    let module = self.line_str()?.to_string();
                    let name = self.line_str()?.to_string();
                    let g = self.resolve(&module, &name)?;
                    let items = self.pop_mark()?;
                    let f = self.alloc(Obj::Global(g));
                    let args = self.alloc(Obj::Tuple(items));
                    let obj = self.call(f, args)?;
                    self.push(obj);
                }
                b'o' => {
                    let items = self.pop_mark()?;
                    let Some((&f, rest)) = items.split_first() else {
                        return Err(self.err("OBJ with an empty mark"));
                    };
                    let args = self.alloc(Obj::Tuple(rest.to_vec()));
                    let obj = self.call(f, args)?;
                    self.push(obj);
                }
                b'b' => {
                    let state = self.pop()?;
                    let target = self.top()?;
                    self.build(target, state)?;
                }
                other => {
                    return Err(self.err(format!("unknown opcode 0x{other:02x}")));
                }
            }
        }
    }

    fn memo_key_line(&mut self) -> Result<u64> {
        let l = self.line_str()?;
        l.trim().parse().map_err(|_| self.err(format!("bad memo key `{l}`")))
    }

    fn pairs(&self, items: Vec<H>) -> Result<Vec<(H, H)>> {
        if !items.len().is_multiple_of(2) {
            return Err(self.err("odd number of items for a dict"));
        }
        Ok(items.chunks_exact(2).map(|c| (c[0], c[1])).collect())
    }

    fn extend_list(&mut self, l: H, items: Vec<H>) -> Result<()> {
        match &mut self.arena[l] {
            Obj::List(v) => {
                v.extend(items);
                Ok(())
            }
            _ => Err(self.err("APPEND(S) on a non-list")),
        }
    }

    fn extend_dict(&mut self, d: H, pairs: Vec<(H, H)>) -> Result<()> {
        match &mut self.arena[d] {
            Obj::Dict(v) => {
                v.extend(pairs);
                Ok(())
            }
            _ => Err(self.err("SETITEM(S) on a non-dict")),
        }
    }
}
