//! The depth / mask / colour decode path (PNG and JPEG), as the capture reader calls it.
#![no_main]
use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    use std::path::Path;
    let _ = behave_data::imageio::decode_depth(Path::new("k0.depth.png"), data);
    let _ = behave_data::imageio::decode_mask(Path::new("k0.person_mask.jpg"), data);
    let _ = behave_data::imageio::decode_mask(Path::new("k0.person_mask.png"), data);
    let _ = behave_data::imageio::decode_color(Path::new("k0.color.jpg"), data);
});
