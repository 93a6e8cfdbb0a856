//! `endonav anatomy table` (to be written).

use std::process::ExitCode;

/// Arguments.
#[derive(clap::Args, Debug)]
pub struct Args {}

/// Run it.
pub fn run(_args: Args) -> anyhow::Result<ExitCode> {
    anyhow::bail!("`anatomy table` is not implemented yet")
}
