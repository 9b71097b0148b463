//! The OpenPose `k*.color.json` keypoint reader.
#![no_main]
use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    let _ = behave_data::openpose::OpenPose::parse(std::path::Path::new("k0.color.json"), data);
});
