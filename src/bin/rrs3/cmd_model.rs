//! `rrs3 model`: prints the model in use.

use anyhow::Result;
use rrs3::Model;

/// Arguments of `rrs3 model`.
#[derive(clap::Args)]
pub struct Args {}

pub fn run(model: &Model, _args: Args) -> Result<()> {
    print!("{}", model.to_toml());
    Ok(())
}
