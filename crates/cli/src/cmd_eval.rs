//! (being written by its owner; see /tmp/team/RULES.md)

/// Arguments (placeholder until the owner lands the real command).
#[derive(clap::Args, Debug)]
pub struct EvalArgs {}

/// Not built yet.
pub fn run_eval(_args: EvalArgs) -> anyhow::Result<()> {
    anyhow::bail!("not built yet")
}

/// Arguments (placeholder until the owner lands the real command).
#[derive(clap::Args, Debug)]
pub struct RenderArgs {}

/// Not built yet.
pub fn run_render(_args: RenderArgs) -> anyhow::Result<()> {
    anyhow::bail!("not built yet")
}

/// Arguments (placeholder until the owner lands the real command).
#[derive(clap::Args, Debug)]
pub struct PlotArgs {}

/// Not built yet.
pub fn run_plot(_args: PlotArgs) -> anyhow::Result<()> {
    anyhow::bail!("not built yet")
}
