//! # behave-pyio
//!
//! Python interchange without Python: a safe allow-list unpickler, a pickle writer for BEHAVE fit
//! files, and npz/npy read/write.
//!
//! - [`pickle::load`] runs a small pickle virtual machine (protocols 0–5) that executes nothing:
//!   it rebuilds plain Python data, numpy arrays (numpy 1.x `numpy.core` and 2.x `numpy._core`
//!   pickles, Fortran order, both byte orders), numpy scalars, scipy sparse matrices and chumpy
//!   `Ch` objects, and refuses every other global with an error naming it.
//! - [`pickle::dump_arrays`] / [`pickle::dumps`] write protocol-2 pickles that CPython + numpy
//!   (1.x and 2.x) load as dicts of numpy arrays, as BEHAVE's `person_fit.pkl` and `<cat>_fit.pkl`.
//! - [`npy`] and [`npz`] read and write `.npy` / `.npz` (stored or deflated), including object
//!   arrays (a pickle after the npy header), as in BEHAVE's `<cat>_fit_contact.npz` `arr_0`.
//!
//! Loaded data is held as [`Value`] (the object graph) and [`NdArray`] (shape + C-order data).

#![warn(missing_docs)]

pub mod array;
pub mod error;
pub mod npy;
pub mod npz;
pub mod pickle;
pub mod value;

pub use array::{ArrayData, DType, NdArray};
pub use error::{Error, Result};
pub use value::{CscMatrix, SparseFormat, Value};
