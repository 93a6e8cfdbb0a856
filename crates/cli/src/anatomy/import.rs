//! `endonav anatomy import` (to be written).

use std::process::ExitCode;

/// Arguments.
#[derive(clap::Args, Debug)]
pub struct Args {}

/// Run it.
pub fn run(_args: Args) -> anyhow::Result<ExitCode> {
    anyhow::bail!("`anatomy import` is not implemented yet")
}
