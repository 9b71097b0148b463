//! The `.npy` reader on arbitrary bytes.
#![no_main]
use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    if let Ok(a) = behave_pyio::npy::from_bytes(data) {
        let _ = a.to_f64();
    }
});
