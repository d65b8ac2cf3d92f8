//! `vlgloc demo-store`: regenerate the bundled demo store.

use clap::Args;
use std::path::PathBuf;

#[derive(Args)]
pub struct DemoStoreArgs {
    /// The map directory to write (created; the files it writes are replaced, others in it
    /// are left alone).
    #[arg(long, default_value = "maps/demo-store")]
    out: PathBuf,
    /// Seed of the sample frames' LiDAR noise (it changes nothing else). The bundled store
    /// was written with 42.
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
