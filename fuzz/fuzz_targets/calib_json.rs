//! The Kinect `calibration.json` (intrinsics) and `config.json` (extrinsics) parsers.
#![no_main]
use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    if let Ok(text) = std::str::from_utf8(data) {
        let p = std::path::Path::new("fuzz.json");
        if let Ok(k) = behave_geom::camera::parse_calibration_json(text, p) {
            // A parsed camera must survive projection and undistortion.
            let _ = k.undistort([0.1, -0.2]);
            let _ = k.pixel_ray([k.width as f64 * 0.5, k.height as f64 * 0.5]);
        }
        let _ = behave_geom::camera::parse_config_json(text, p);
    }
});
