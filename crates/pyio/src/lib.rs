//! # behave-pyio
//!
//! Python interchange without Python: a safe allow-list unpickler, a pickle writer for BEHAVE fit files, and npz/npy read/write.
