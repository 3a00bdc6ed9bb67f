//! Embedded workers (`--workers N`): the very same `run_worker` a remote
//! `aerosph-worker` process runs, speaking HTTP to this server's own address
//! with the worker token. They hold no database handle.

use std::net::{IpAddr, Ipv4Addr, Ipv6Addr, SocketAddr};
use std::path::Path;

#[cfg(feature = "embedded-workers")]
use aerosph_runner::{DeviceOffer, WorkerConfig, run_worker};
use tokio::task::JoinHandle;
use tokio_util::sync::CancellationToken;

/// The address a local client reaches a listener on (wildcards → loopback).
pub fn local_url(addr: SocketAddr) -> String {
    let ip = match addr.ip() {
        IpAddr::V4(ip) if ip.is_unspecified() => IpAddr::V4(Ipv4Addr::LOCALHOST),
        IpAddr::V6(ip) if ip.is_unspecified() => IpAddr::V6(Ipv6Addr::LOCALHOST),
        ip => ip,
    };
    format!("http://{}", SocketAddr::new(ip, addr.port()))
}

#[cfg(feature = "embedded-workers")]
fn host_name() -> String {
    std::fs::read_to_string("/proc/sys/kernel/hostname")
        .ok()
        .map(|s| s.trim().to_string())
        .filter(|s| !s.is_empty())
        .or_else(|| std::env::var("HOSTNAME").ok())
        .unwrap_or_else(|| "localhost".to_string())
}

/// Starts `n` workers; each stops (handing its job back) when `shutdown` fires.
#[cfg(feature = "embedded-workers")]
pub fn spawn(
    n: usize,
    server_url: &str,
    token: &str,
    data_dir: &Path,
    shutdown: &CancellationToken,
) -> Vec<JoinHandle<()>> {
    let host = host_name();
    (0..n)
        .map(|i| {
            let cfg = WorkerConfig {
                server_url: server_url.to_string(),
                token: Some(token.to_string()),
                offer: DeviceOffer::Auto,
                work_dir: data_dir.join("workers").join(i.to_string()),
                worker_id: format!("{host}/embedded-{i}"),
                once: false,
                memory_limit: None,
            };
            let shutdown = shutdown.clone();
            tokio::spawn(async move {
                let id = cfg.worker_id.clone();
                if let Err(e) = run_worker(cfg, shutdown).await {
                    tracing::error!(worker = %id, error = format!("{e:#}"), "embedded worker stopped");
                }
            })
        })
        .collect()
}

/// Built without the worker crate: only `--workers 0` is possible.
#[cfg(not(feature = "embedded-workers"))]
pub fn spawn(
    n: usize,
    _server_url: &str,
    _token: &str,
    _data_dir: &Path,
    _shutdown: &CancellationToken,
) -> Vec<JoinHandle<()>> {
    if n > 0 {
        tracing::warn!(
            workers = n,
            "built without the embedded-workers feature: no embedded workers run"
        );
    }
    Vec::new()
}
