//! The `.npz` (zip of npy members) reader on arbitrary bytes.
#![no_main]
use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    let _ = behave_pyio::npz::read_bytes(data);
});
