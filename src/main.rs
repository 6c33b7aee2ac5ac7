//! vibrotwin: controller and digital twin of a finned vibratory conveyor.

use clap::Parser;

/// Bead arrays on cache lines, so that two threads never share one (see `sim::speed::alloc`).
#[global_allocator]
static ALLOC: sim::speed::alloc::LineAligned = sim::speed::alloc::LineAligned;

fn main() -> anyhow::Result<()> {
    tracing_subscriber::fmt()
        .with_env_filter(
            tracing_subscriber::EnvFilter::try_from_default_env()
                .unwrap_or_else(|_| tracing_subscriber::EnvFilter::new("info")),
        )
        .with_writer(std::io::stderr)
        .init();
    vibrotwin::cli::Cli::parse().run()
}
