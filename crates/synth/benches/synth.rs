//! Simulator throughput: frames per second for 4 views at 640×480 with all outputs (colour,
//! depth, three masks, keypoints, fits, meshes, contacts), and bytes written per frame.
//! Run: `cargo bench -p behave-synth --bench synth`.

use behave_synth::generate::{BodyChoice, SynthConfig};

fn main() {
    let frames = 6;
    for (label, body) in [("open body", BodyChoice::Open), ("capsule body", BodyChoice::Capsule)] {
        let cfg = SynthConfig {
            sequences: 1,
            frames,
            objects: vec!["boxmedium".into()],
            body,
            force: true,
            ..SynthConfig::default()
        };
        let dir = std::env::temp_dir().join(format!("behave-synth-bench-{}", std::process::id()));
        let mut bytes = 0;
        let secs = behave_geom::timing::median_secs(3, || {
            let s = behave_synth::generate(&cfg, &dir).expect("synth");
            bytes = s.bytes;
        });
        let _ = std::fs::remove_dir_all(&dir);
        println!(
            "synth 640x480 x4 views, {label}: {:.2} frames/s ({:.3} s per sequence of {frames} frames incl. motion), {:.0} kB per frame",
            frames as f64 / secs,
            secs,
            bytes as f64 / frames as f64 / 1e3
        );
    }
}
