//! (being written by its owner; see /tmp/team/RULES.md)

/// Arguments (placeholder until the owner lands the real command).
#[derive(clap::Args, Debug)]
pub struct SynthArgs {}

/// Not built yet.
pub fn run_synth(_args: SynthArgs) -> anyhow::Result<()> {
    anyhow::bail!("not built yet")
}
