//! Builds the committed pose prior `crates/fit/assets/pose_prior.json` from the simulator's
//! TRAINING-split motions only (BEHAVE's training dates Date01/02/04–07; the test date Date03 is
//! never used): every object × every action it supports, 90 frames at 30 fps each, every 3rd
//! frame's pose, on the open male body with the training subjects' shapes. Seeds are fixed.
//!
//! Run: `cargo run --release -p behave-fit --example build_prior`

use behave_fit::prior::PosePrior;
use behave_synth::motion::{actions_for, simulate, subject_betas};
use behave_synth::objects::{OBJECT_NAMES, build};
use behave_synth::rig::Rig;

const TRAIN_DATES: [&str; 6] = ["Date01", "Date02", "Date04", "Date05", "Date06", "Date07"];
const TRAIN_SUBJECTS: [u32; 5] = [1, 2, 6, 7, 8];

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let body = behave_body::resolve("open-male")?;
    let mut poses = Vec::new();
    let mut k = 0usize;
    let mut sequences = 0;
    for obj in OBJECT_NAMES {
        let model = build(obj)?;
        for action in actions_for(obj) {
            let date = TRAIN_DATES[k % TRAIN_DATES.len()];
            let sub = TRAIN_SUBJECTS[k % TRAIN_SUBJECTS.len()];
            let rig = Rig::new(date, 640, 480, false)?;
            match simulate(&body, &subject_betas(sub), &model, action, &rig, 90, 1000 + k as u64) {
                Ok(frames) => {
                    sequences += 1;
                    poses.extend(frames.iter().step_by(3).map(|f| f.params.pose.clone()));
                }
                Err(e) => eprintln!("skipping {obj}/{action}: {e}"),
            }
            k += 1;
        }
    }
    let source = format!(
        "behave-synth training motions (dates {}, subjects {:?}): {sequences} sequences, {} poses, seeds 1000+",
        TRAIN_DATES.join("/"),
        TRAIN_SUBJECTS,
        poses.len()
    );
    let prior = PosePrior::estimate(&poses, &source)?;
    let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("assets/pose_prior.json");
    std::fs::write(&path, prior.to_json())?;
    println!("{source}\nwrote {}", path.display());
    Ok(())
}
