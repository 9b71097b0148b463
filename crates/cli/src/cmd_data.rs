//! (being written by its owner; see /tmp/team/RULES.md)

/// Arguments (placeholder until the owner lands the real command).
#[derive(clap::Args, Debug)]
pub struct InfoArgs {}

/// Not built yet.
pub fn run_info(_args: InfoArgs) -> anyhow::Result<()> {
    anyhow::bail!("not built yet")
}

/// Arguments (placeholder until the owner lands the real command).
#[derive(clap::Args, Debug)]
pub struct LiftArgs {}

/// Not built yet.
pub fn run_lift(_args: LiftArgs) -> anyhow::Result<()> {
    anyhow::bail!("not built yet")
}

/// Arguments (placeholder until the owner lands the real command).
#[derive(clap::Args, Debug)]
pub struct ContactsArgs {}

/// Not built yet.
pub fn run_contacts(_args: ContactsArgs) -> anyhow::Result<()> {
    anyhow::bail!("not built yet")
}
