//! `aerosph-dev`: the development tools of aerosph, kept out of the service's
//! binaries (the server and the worker do not depend on this crate).

mod bench;
mod checkpoint;
mod checkpoint_resume;
mod memory;
mod tracers_bench;
mod validate;
mod verify;

use clap::{Parser, Subcommand};

#[derive(Debug, Parser)]
#[command(name = "aerosph-dev", version, about)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Debug, Subcommand)]
enum Command {
    /// Run the validation cases on several backends and compare them.
    Verify(verify::Args),
    /// Throughput benchmark of a backend.
    Bench(bench::Args),
    /// What one job checkpoint costs: download, encode, write (and read).
    Checkpoint(checkpoint::Args),
    /// The worker's memory check on this machine: free memory, and which sizes it refuses.
    Memory(memory::Args),
    /// Run the validation table's cases and write bench/results/validation.md.
    Validate(validate::Args),
    /// What passive tracers cost beside the air: ms/step without and with them.
    TracersBench(tracers_bench::Args),
}

fn main() -> std::process::ExitCode {
    aerosph_runner::cli_edge::run_main(|| match Cli::parse().command {
        Command::Verify(a) => verify::run(a),
        Command::Bench(a) => bench::run(a),
        Command::Checkpoint(a) => checkpoint::run(a),
        Command::Memory(a) => memory::run(a),
        Command::Validate(a) => validate::run(a),
        Command::TracersBench(a) => tracers_bench::run(a),
    })
}
