//! `behave demo`: the README's main job. Until the simulator and tracker exist it runs what exists
//! and says plainly what is not built yet.

/// Arguments of `behave demo`.
#[derive(clap::Args, Debug)]
pub struct Args {
    /// Output folder for the capture, fits, metrics and pictures.
    #[arg(long, default_value = "demo_out")]
    pub out: std::path::PathBuf,
    /// Random seed (same seed, same output).
    #[arg(long, default_value_t = 0)]
    pub seed: u64,
}

/// Runs the demo.
pub fn run(args: Args) -> anyhow::Result<()> {
    println!("behave demo (seed {}, output {})", args.seed, args.out.display());
    println!("Not built yet: capture simulator, tracker, evaluation, pictures.");
    Ok(())
}
