//! Bounds on numeric command-line arguments, checked by clap before any work starts, so an
//! absurd value (`--threads 100000`, `--frames 1e9`, `--threshold nan`) is a clear usage error
//! naming the option rather than minutes of thread spawning, an abort or silently wrong files.

use clap::builder::{RangedU64ValueParser, TypedValueParser, ValueParser};

/// Most worker threads `--threads` accepts.
pub const MAX_THREADS: u64 = 1024;
/// Most sequences `behave synth --sequences` writes.
pub const MAX_SEQUENCES: u64 = 10_000;
/// Most frames per sequence `behave synth --frames` writes (BEHAVE's longest is ~ 600 at 1 fps,
/// ~ 18,000 at 30 fps).
pub const MAX_FRAMES: u64 = 100_000;
/// Most surface samples / query points an option accepts (`--samples`, `--points`,
/// `--chamfer-samples`): 10 million points are ~ 120 MB of `f32` triples.
pub const MAX_SAMPLES: u64 = 10_000_000;
/// Most pixels of a simulated image side (`--resolution`): BEHAVE's Kinects are 2048 × 1536.
pub const MAX_IMAGE_SIDE: u32 = 8192;

/// A `usize` option in `min..=max`.
pub fn usize_in(min: u64, max: u64) -> ValueParser {
    ValueParser::new(RangedU64ValueParser::<usize>::new().range(min..=max))
}

/// An `f32` option that must be finite and within `min..=max` (`min` exclusive when
/// `min_exclusive`): NaN, infinities and out-of-range values are usage errors.
pub fn f32_in(min: f32, max: f32, min_exclusive: bool) -> ValueParser {
    ValueParser::new(clap::builder::StringValueParser::new().try_map(move |s: String| {
        let x: f32 = s.trim().parse().map_err(|e| format!("`{s}` is not a number: {e}"))?;
        let low_ok = if min_exclusive { x > min } else { x >= min };
        if !x.is_finite() || !low_ok || x > max {
            let open = if min_exclusive { "(" } else { "[" };
            return Err(format!("{x} is not a finite number in {open}{min}, {max}]"));
        }
        Ok(x)
    }))
}

/// An `f64` option that must be finite and within `(min, max]`.
pub fn f64_pos(min: f64, max: f64) -> ValueParser {
    ValueParser::new(clap::builder::StringValueParser::new().try_map(move |s: String| {
        let x: f64 = s.trim().parse().map_err(|e| format!("`{s}` is not a number: {e}"))?;
        if !x.is_finite() || x <= min || x > max {
            return Err(format!("{x} is not a finite number in ({min}, {max}]"));
        }
        Ok(x)
    }))
}

#[cfg(test)]
mod tests {
    use super::*;
    use clap::Parser;

    #[derive(Parser, Debug)]
    struct T {
        #[arg(long, value_parser = usize_in(1, MAX_FRAMES))]
        frames: usize,
        #[arg(long, value_parser = f32_in(0.0, 1.0, true))]
        voxel: f32,
    }

    #[test]
    fn bounds_reject_absurd_values_naming_the_option() {
        let ok = T::try_parse_from(["t", "--frames", "5", "--voxel", "0.01"]).unwrap();
        assert_eq!((ok.frames, ok.voxel), (5, 0.01));
        for (f, v) in [("1000000000", "0.01"), ("0", "0.01"), ("5", "nan"), ("5", "-1"), ("5", "0")]
        {
            let e = T::try_parse_from(["t", "--frames", f, "--voxel", v]).unwrap_err().to_string();
            assert!(e.contains("--frames") || e.contains("--voxel"), "{e}");
        }
        let e = T::try_parse_from(["t", "--frames", "5", "--voxel", "inf"]).unwrap_err();
        assert!(e.to_string().contains("finite"), "{e}");
    }
}
