//! The OBJ reader on arbitrary text.
#![no_main]
use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    if let Ok(text) = std::str::from_utf8(data) {
        let _ = behave_geom::obj::from_str(text, std::path::Path::new("fuzz.obj"));
    }
});
