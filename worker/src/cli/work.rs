//! `aerosph-worker work` — not built yet; the issue that owns it replaces this file.

#[derive(Debug, clap::Args)]
pub struct Args {}

pub fn run(_args: Args) -> anyhow::Result<()> {
    anyhow::bail!("'work' is not built yet")
}
