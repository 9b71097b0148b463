//! (being written by its owner; see /tmp/team/RULES.md)

/// Arguments (placeholder until the owner lands the real command).
#[derive(clap::Args, Debug)]
pub struct TrainArgs {}

/// Not built yet.
pub fn run_train(_args: TrainArgs) -> anyhow::Result<()> {
    anyhow::bail!("not built yet")
}

/// Arguments (placeholder until the owner lands the real command).
#[derive(clap::Args, Debug)]
pub struct PredictArgs {}

/// Not built yet.
pub fn run_predict(_args: PredictArgs) -> anyhow::Result<()> {
    anyhow::bail!("not built yet")
}
