//! `aerosph-dev memory [--backend cuda|cpu] [--particles N,…]`: the worker's
//! memory check before it lays out a job (`aerosph_runner::memory`), on this
//! machine: what it reads as free (MemAvailable, the device's free memory),
//! what each size needs, and whether a job of that size would be refused.
//! Compare the free device memory with `nvidia-smi --query-gpu=memory.free`.

use aerosph_api::Device;
use aerosph_runner::memory::{check, free_now, need};
use anyhow::bail;

#[derive(Debug, clap::Args)]
pub struct Args {
    /// cuda or cpu.
    #[arg(long, default_value = "cuda")]
    pub backend: String,
    /// Particle counts to check, comma-separated.
    #[arg(long, value_delimiter = ',', default_value = "4000000,2000000000")]
    pub particles: Vec<u64>,
}

const GIB: f64 = (1u64 << 30) as f64;

fn gib(v: Option<u64>) -> String {
    v.map_or("unknown".into(), |b| format!("{:.2} GiB", b as f64 / GIB))
}

pub fn run(args: Args) -> anyhow::Result<()> {
    let backend = match args.backend.as_str() {
        "cuda" => Device::Cuda,
        "cpu" => Device::Cpu,
        other => bail!("unknown backend `{other}` (cpu or cuda)"),
    };
    let free = free_now(backend, None);
    if backend == Device::Cuda && free.device.is_none() {
        bail!("no CUDA device's free memory could be read");
    }
    println!(
        "free: host {} (MemAvailable), device {}",
        gib(free.host),
        gib(free.device)
    );
    for &n in &args.particles {
        let need = need(n, backend);
        let verdict = match check(n, backend, free) {
            Ok(()) => "fits".to_string(),
            Err(e) => format!("refused: {e}"),
        };
        println!(
            "{n:>12} particles on {}: need host {}, device {}: {verdict}",
            args.backend,
            gib(Some(need.host)),
            gib(Some(need.device))
        );
    }
    Ok(())
}
