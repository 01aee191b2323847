//! `rrs3 bench`: times the library's hot paths on this machine, like MuJoCo's `testspeed`.

use anyhow::Result;
use rrs3::analysis::bench::{run_all, BenchConfig};
use rrs3::Model;

/// Arguments of `rrs3 bench`.
#[derive(clap::Args)]
pub struct Args {
    /// Print JSON {"ik_ns": ..., ...} instead of a table.
    #[arg(long)]
    pub json: bool,
    /// Quick run with fewer batches (less precise).
    #[arg(long)]
    pub quick: bool,
}

pub fn run(model: &Model, a: Args) -> Result<()> {
    let cfg = if a.quick {
        BenchConfig::quick()
    } else {
        BenchConfig::default()
    };
    let results = run_all(model, &cfg)?;
    if a.json {
        let map: serde_json::Map<String, serde_json::Value> = results
            .iter()
            .map(|r| (r.key.to_string(), r.value.into()))
            .collect();
        println!("{}", serde_json::to_string_pretty(&map)?);
    } else {
        println!("{:<28} {:>14}  what", "entry", "median");
        for r in &results {
            println!("{:<28} {:>14.1}  {}", r.key, r.value, r.what);
        }
    }
    Ok(())
}
