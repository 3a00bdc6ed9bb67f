//! `aerosph-worker --server URL …` — run as a job worker until SIGTERM/ctrl-c.

use std::path::PathBuf;

use anyhow::Context as _;
use tokio_util::sync::CancellationToken;
use tracing::{info, warn};

use aerosph_runner::{DeviceOffer, WorkerConfig, run_worker};

#[derive(Debug, clap::Args)]
pub struct Args {
    /// Base URL of the aerosph server, e.g. http://127.0.0.1:8080.
    #[arg(long, env = "AEROSPH_SERVER", value_name = "URL")]
    pub server: Option<String>,
    /// Worker token, sent as `Authorization: Bearer`.
    #[arg(
        long,
        env = "AEROSPH_WORKER_TOKEN",
        value_name = "T",
        hide_env_values = true
    )]
    pub token: Option<String>,
    /// Solver backends to offer: auto (CUDA when a GPU is usable, else CPU), cuda or cpu.
    #[arg(long, env = "AEROSPH_BACKEND", value_enum, default_value_t = DeviceOffer::Auto)]
    pub backend: DeviceOffer,
    /// Model cache and per-job scratch space.
    #[arg(
        long,
        env = "AEROSPH_WORK_DIR",
        value_name = "DIR",
        default_value = "./aerosph-work"
    )]
    pub work_dir: PathBuf,
    /// Name reported to the server (default: <hostname>/<backend>).
    #[arg(long, env = "AEROSPH_WORKER_ID", value_name = "ID")]
    pub worker_id: Option<String>,
    /// Exit after one job; the exit status says whether it succeeded.
    #[arg(long, env = "AEROSPH_ONCE")]
    pub once: bool,
    /// The most memory in bytes a job may use on this worker, host and
    /// device alike (default: what is free); a job whose estimate needs
    /// more fails permanently before it allocates. An ops and test knob.
    #[arg(long, env = "AEROSPH_MEMORY_LIMIT", value_name = "BYTES")]
    pub memory_limit: Option<u64>,
}

pub fn run(args: Args) -> anyhow::Result<()> {
    let Some(server_url) = args.server else {
        anyhow::bail!(
            "give --server URL (or AEROSPH_SERVER) to run as a worker, or a subcommand (see --help)"
        );
    };
    let worker_id = args
        .worker_id
        .unwrap_or_else(|| format!("{}/{}", hostname(), args.backend));
    let cfg = WorkerConfig {
        server_url,
        token: args.token,
        offer: args.backend,
        work_dir: args.work_dir,
        worker_id,
        once: args.once,
        memory_limit: args.memory_limit,
    };
    let rt = tokio::runtime::Builder::new_multi_thread()
        .enable_all()
        .build()
        .context("starting the async runtime")?;
    rt.block_on(async move {
        let shutdown = CancellationToken::new();
        tokio::spawn(watch_signals(shutdown.clone()));
        Ok(run_worker(cfg, shutdown).await?)
    })
}

/// First SIGTERM or ctrl-c: stop cleanly (the running job is uploaded and
/// handed back). A second one: exit at once.
async fn watch_signals(shutdown: CancellationToken) {
    let mut count = 0;
    loop {
        if let Err(e) = next_signal().await {
            warn!(error = %e, "cannot listen for signals; stop the worker with SIGKILL");
            return;
        }
        count += 1;
        if count == 1 {
            info!(
                "shutdown requested: finishing the current step, uploading, handing the job back"
            );
            shutdown.cancel();
        } else {
            warn!("second shutdown signal: exiting now");
            std::process::exit(130);
        }
    }
}

#[cfg(unix)]
async fn next_signal() -> std::io::Result<()> {
    use tokio::signal::unix::{SignalKind, signal};
    let mut term = signal(SignalKind::terminate())?;
    tokio::select! {
        r = tokio::signal::ctrl_c() => r,
        _ = term.recv() => Ok(()),
    }
}

#[cfg(not(unix))]
async fn next_signal() -> std::io::Result<()> {
    tokio::signal::ctrl_c().await
}

fn hostname() -> String {
    std::fs::read_to_string("/proc/sys/kernel/hostname")
        .ok()
        .map(|s| s.trim().to_string())
        .filter(|s| !s.is_empty())
        .or_else(|| std::env::var("HOSTNAME").ok().filter(|s| !s.is_empty()))
        .unwrap_or_else(|| "worker".to_string())
}
