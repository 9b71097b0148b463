//! The PLY reader (ASCII and binary) on arbitrary bytes.
#![no_main]
use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    let _ = behave_geom::ply::from_bytes(data, std::path::Path::new("fuzz.ply"));
});
