//! The allow-list unpickler on arbitrary bytes: must return Ok or Err, never panic or exhaust memory.
#![no_main]
use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    if let Ok(v) = behave_pyio::pickle::load(data) {
        // Converting what was loaded is part of every reader's path (fits, models).
        let _ = v.to_ndarray();
    }
});
