//! Writes a PNG contact sheet of one simulated frame: the 4 colour views (top row), then the
//! depth maps, person masks and object masks of each view.
//! Run: `cargo run --release -p behave-synth --example contact_sheet -- docs/synth_contact_sheet.png`.

use behave_data::Capture;
use behave_synth::generate::SynthConfig;

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let out = std::env::args().nth(1).unwrap_or_else(|| "docs/synth_contact_sheet.png".into());
    let dir = std::env::temp_dir().join(format!("behave-synth-sheet-{}", std::process::id()));
    let cfg = SynthConfig {
        sequences: 1,
        frames: 3,
        // A box turned over in the hands: the middle frame shows it on its side.
        objects: vec!["boxmedium".into()],
        actions: vec!["lift".into()],
        ..SynthConfig::default()
    };
    behave_synth::generate(&cfg, &dir)?;
    let cap = Capture::open(&dir)?;
    let seq = cap.sequence(&cap.sequences[0])?;
    let frame = seq.frame_list().into_iter().nth(1).ok_or("no frame")?;
    let (w, h) = (320u32, 240u32);
    let mut sheet = image::RgbImage::new(4 * w, 4 * h);
    for k in 0..4u32 {
        let c = frame.color(k)?;
        let d = frame.depth(k)?;
        let pm = frame.person_mask(k)?;
        let om = frame.object_mask(k)?;
        let (cw, ch) = (c.width as usize, c.height as usize);
        for y in 0..h {
            for x in 0..w {
                let (sx, sy) = ((x as usize * cw) / w as usize, (y as usize * ch) / h as usize);
                let i = sy * cw + sx;
                sheet.put_pixel(k * w + x, y, image::Rgb(c.pixel(i)));
                let dv = d.data[i];
                let g = if dv == 0 {
                    0
                } else {
                    (255.0 * (1.0 - ((dv as f64 - 500.0) / 5500.0).clamp(0.0, 1.0))) as u8
                };
                sheet.put_pixel(k * w + x, h + y, image::Rgb([g, g, g]));
                let p = if pm.data[i] { 255 } else { 0 };
                sheet.put_pixel(k * w + x, 2 * h + y, image::Rgb([p, p, p]));
                let o = if om.data[i] { 255 } else { 0 };
                sheet.put_pixel(k * w + x, 3 * h + y, image::Rgb([o, o / 2, 0]));
            }
        }
    }
    sheet.save(&out)?;
    let _ = std::fs::remove_dir_all(&dir);
    println!("wrote {out} ({})", seq.name);
    Ok(())
}
