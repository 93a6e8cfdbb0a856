//! `endonav anatomy generate` and `augment` (to be written).

use std::process::ExitCode;

/// Arguments of `generate`.
#[derive(clap::Args, Debug)]
pub struct Args {}

/// Arguments of `augment`.
#[derive(clap::Args, Debug)]
pub struct AugmentArgs {}

/// Run `generate`.
pub fn run(_args: Args) -> anyhow::Result<ExitCode> {
    anyhow::bail!("`anatomy generate` is not implemented yet")
}

/// Run `augment`.
pub fn run_augment(_args: AugmentArgs) -> anyhow::Result<ExitCode> {
    anyhow::bail!("`anatomy augment` is not implemented yet")
}
