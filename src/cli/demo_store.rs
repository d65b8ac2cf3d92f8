//! `vlgloc demo-store`: regenerate the bundled demo store.

use clap::Args;
use std::path::PathBuf;

#[derive(Args)]
pub struct DemoStoreArgs {
    #[arg(long, default_value = "maps/demo-store")]
    out: PathBuf,
    #[arg(long, default_value_t = 0)]
    seed: u64,
}

pub fn run(args: DemoStoreArgs) -> anyhow::Result<()> {
    let params = vlgloc::sim::demo_store::DemoStoreParams {
        seed: args.seed,
        ..Default::default()
    };
    vlgloc::sim::demo_store::regenerate(&args.out, &params)?;
    println!("wrote the demo store to {}", args.out.display());
    Ok(())
}
