//! Pickle reading and writing with no Python and no code execution.
//!
//! [`load`] interprets protocols 0–5. Only an allow-list of globals is understood (numpy arrays,
//! dtypes and scalars, `_codecs.encode`, `copyreg._reconstructor`, `builtins.object`/`set`/
//! `frozenset`/`bytes`/`bytearray`, `collections.OrderedDict`, scipy `csc`/`csr`/`coo` matrices and
//! chumpy classes); these are *interpreted*, never imported or called. Any other global is an
//! [`Error::UnsupportedGlobal`] naming `module.name`. Persistent ids, the extension registry and
//! out-of-band buffers are refused. Truncated or corrupt input gives an error, never a panic.
//!
//! [`dumps`] / [`dump_arrays`] write protocol 2 in the form CPython 3 itself writes numpy arrays
//! (`numpy.core.multiarray._reconstruct` + `_codecs.encode` payloads), which numpy 1.x and 2.x
//! both load.

mod convert;
mod globals;
mod text;
mod vm;
mod writer;

use std::path::Path;

use crate::error::{Error, Result};
use crate::value::Value;

pub use writer::{dump_arrays, dumps};

/// Deepest container nesting [`load`] converts (deeper input is rejected, not overflowed).
pub const MAX_DEPTH: usize = 256;

/// Most Python objects one [`load`] builds (2²² ≈ 4.2 million; about 250 MB of bookkeeping).
/// Real model and fit pickles hold a few thousand (their arrays are single objects); a larger
/// count is a damaged or hostile file, refused before it can exhaust memory.
pub const MAX_OBJECTS: usize = 1 << 22;

/// Parses a pickle into a [`Value`]. Bytes after the `STOP` opcode are ignored, as Python does.
///
/// Errors: truncated/corrupt data, unknown opcodes, globals outside the allow-list (named),
/// persistent ids, out-of-band buffers, nesting deeper than [`MAX_DEPTH`], more than [`MAX_OBJECTS`]
/// objects, or shared references
/// that would expand to far more data than the input holds.
pub fn load(bytes: &[u8]) -> Result<Value> {
    vm::run(bytes)
}

/// Reads and parses the pickle file at `path`; errors are prefixed with the path.
pub fn load_file(path: impl AsRef<Path>) -> Result<Value> {
    let path = path.as_ref();
    let bytes =
        std::fs::read(path).map_err(|source| Error::Io { path: path.to_path_buf(), source })?;
    load(&bytes).map_err(|e| e.context(path.display().to_string()))
}
