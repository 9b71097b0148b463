//! (being written by its owner; see /tmp/team/RULES.md)

/// Arguments (placeholder until the owner lands the real command).
#[derive(clap::Args, Debug)]
pub struct TrackArgs {}

/// Not built yet.
pub fn run_track(_args: TrackArgs) -> anyhow::Result<()> {
    anyhow::bail!("not built yet")
}
