//! The aerosph service as a library, so tests start it in-process:
//! [`start`] binds, migrates, spawns the lease reaper and the embedded
//! workers, and returns a handle with the bound address.
//!
//! Code map, in layers (a module imports from its own layer or below):
//! - `serve` (the accept loop: hyper with header-read and idle timeouts),
//!   `app` (the router and its layers), `origin_guard` (Host and Origin
//!   checks against foreign web pages);
//! - `openapi` (the document, generated from the handlers, and its route),
//!   `routes/*` (handlers by area), `auth`, `dashboard`;
//! - `state` (`AppState`, what every handler shares), `extract`,
//!   `download` (Range), `error`;
//! - persistence, the only place with SQL: `queue` (the job state machine,
//!   one conditional UPDATE per transition, each committed with its event),
//!   one store per table (`model_store`, `job_store`, `artifact_store`,
//!   `event_store`, `worker_store`, `checkpoint_store`, `study_store`: the
//!   comfort studies' rows, events, artifacts and fitted climates), `db` (the SQLite or Postgres pool, each
//!   query written once for both; migrations, ping);
//! - `estimate` (what a job will cost: the geometry's layout, the tunnel's
//!   plan and time step, the fleet's measured rates; no SQL);
//! - `study_request` (a study's body decoded field by field, its job
//!   scenarios), `study_follow` (the loop that moves studies along their
//!   jobs), `study_aggregate` (the comfort aggregation under its lease);
//! - `retention` (the sweep that deletes finished jobs' outputs),
//!   `log_limit` (the per-job token bucket of worker log lines);
//! - `config` (flags/env/file), `storage` (uploads → `temp_file`, the
//!   `blob_store` of models and artifacts: local folder or S3; `sweep` of
//!   orphaned objects), `hub` (in-process
//!   wake-ups for long-polls and SSE), `fanout` (the hub across servers on
//!   Postgres: LISTEN/NOTIFY), `metrics` (request counters),
//!   `embedded` (in-process workers, HTTP only).

pub mod app;
pub mod artifact_store;
pub mod auth;
pub mod blob_store;
pub mod checkpoint_store;
pub mod comparison_answer;
pub mod comparison_store;
pub mod config;
pub mod dashboard;
pub mod db;
pub mod device_check;
pub mod download;
pub mod embedded;
pub mod error;
pub mod estimate;
pub mod event_store;
pub mod extract;
pub mod fanout;
pub mod hub;
pub mod job_store;
pub mod log_limit;
pub mod metrics;
pub mod model_lock;
pub mod model_store;
pub mod openapi;
pub mod origin_guard;
pub mod queue;
pub mod retention;
pub mod routes;
pub mod serve;
pub mod state;
pub mod storage;
pub mod study_aggregate;
pub mod study_follow;
pub mod study_request;
pub mod study_store;
pub mod sweep;
pub mod temp_file;
pub mod tracer_checks;
pub mod worker_store;

use std::net::SocketAddr;
use std::sync::Arc;
use std::time::Duration;

use anyhow::Context as _;
use tokio::task::JoinHandle;
use tokio_util::sync::CancellationToken;

pub use config::{Args, Config};

use crate::state::{AppState, Shared};

/// A running server.
pub struct Server {
    addr: SocketAddr,
    worker_token: String,
    state: AppState,
    workers_stop: CancellationToken,
    workers: Vec<JoinHandle<()>>,
    serve: JoinHandle<()>,
    reaper: JoinHandle<()>,
    fanout: Vec<JoinHandle<()>>,
    retention: JoinHandle<()>,
    studies: JoinHandle<()>,
}

impl Server {
    pub fn addr(&self) -> SocketAddr {
        self.addr
    }

    /// `http://host:port`, reachable from this machine.
    pub fn url(&self) -> String {
        embedded::local_url(self.addr)
    }

    /// The worker token in force (generated when none was configured).
    pub fn worker_token(&self) -> &str {
        &self.worker_token
    }

    /// Stops cleanly: embedded workers first (they hand their jobs back over
    /// HTTP), then long-polls and event streams, then the listener.
    pub async fn shutdown(self) -> anyhow::Result<()> {
        self.workers_stop.cancel();
        for w in self.workers {
            if tokio::time::timeout(Duration::from_secs(120), w)
                .await
                .is_err()
            {
                tracing::warn!("an embedded worker did not stop within 120 s");
            }
        }
        self.state.shutdown.cancel();
        self.reaper.abort();
        for f in self.fanout {
            f.abort();
        }
        self.retention.abort();
        self.studies.abort();
        self.serve.await.context("the HTTP server task")?;
        self.state.db.close().await;
        Ok(())
    }
}

/// Opens the data directory, binds `cfg.listen` and serves.
pub async fn start(mut cfg: Config) -> anyhow::Result<Server> {
    cfg.check()?;
    tokio::fs::create_dir_all(&cfg.data_dir)
        .await
        .with_context(|| format!("creating the data directory {}", cfg.data_dir.display()))?;
    let db = db::open(cfg.database_url.as_deref(), &cfg.data_dir).await?;
    let storage = storage::Storage::open(&cfg.data_dir, &cfg.storage)
        .await
        .with_context(|| format!("preparing storage in {}", cfg.data_dir.display()))?;
    let worker_token = match &cfg.worker_token {
        Some(t) => t.clone(),
        None => {
            tracing::info!(
                "no worker token configured: generated one for the embedded workers \
                 (set --worker-token to let remote workers in)"
            );
            queue::random_token()
        }
    };
    let listener = tokio::net::TcpListener::bind(cfg.listen)
        .await
        .with_context(|| format!("listening on {}", cfg.listen))?;
    let addr = listener.local_addr()?;
    // From here on the real port (`listen` may have asked for port 0): the
    // Host check allows the address clients actually reach.
    cfg.listen = addr;
    let hub = Arc::new(hub::Hub::default());
    let shutdown = CancellationToken::new();
    let fanout = match &db {
        db::Db::Postgres(pool) => fanout::spawn(pool.clone(), hub.clone(), shutdown.clone()),
        db::Db::Sqlite(_) => Vec::new(),
    };
    let state = AppState(Arc::new(Shared {
        db,
        storage,
        hub,
        metrics: metrics::Metrics::default(),
        worker_token: worker_token.clone(),
        shutdown,
        model_files: model_lock::ModelFiles::default(),
        config: cfg,
    }));
    let reaper = tokio::spawn(reap_forever(state.clone()));
    let retention = tokio::spawn(retention::sweep_forever(state.clone()));
    let studies = tokio::spawn(study_follow::follow_forever(state.clone()));
    tokio::spawn(sweep_once(state.clone()));
    let app = app::router(state.clone());
    let stop = state.shutdown.clone();
    let serve = tokio::spawn(serve::serve(
        listener,
        app,
        state.config.header_read_timeout,
        stop,
    ));
    let workers_stop = CancellationToken::new();
    let url = embedded::local_url(addr);
    let workers = embedded::spawn(
        state.config.workers,
        &url,
        &worker_token,
        &state.config.data_dir,
        &workers_stop,
    );
    tracing::info!(%url, workers = state.config.workers, data_dir = %state.config.data_dir.display(),
        client_auth = state.config.client_token.is_some(), "aerosph-server listening");
    Ok(Server {
        addr,
        worker_token,
        state,
        workers_stop,
        workers,
        serve,
        reaper,
        fanout,
        retention,
        studies,
    })
}

/// Removes artifact objects left by a crash (see `sweep`), once at start.
async fn sweep_once(st: AppState) {
    match sweep::orphans(&st.storage, &st.db).await {
        Ok(0) => {}
        Ok(n) => tracing::info!(objects = n, "orphaned artifact objects removed"),
        Err(e) => tracing::warn!(error = ?e.body.error.message, "orphan sweep failed"),
    }
}

/// Returns expired leases to the queue, a few times per lease.
async fn reap_forever(st: AppState) {
    let every = (st.config.lease / 4).clamp(Duration::from_millis(200), Duration::from_secs(5));
    let mut tick = tokio::time::interval(every);
    tick.set_missed_tick_behavior(tokio::time::MissedTickBehavior::Delay);
    loop {
        tokio::select! {
            _ = tick.tick() => {}
            _ = st.shutdown.cancelled() => return,
        }
        match st.queue().reap().await {
            Ok(0) => {}
            Ok(n) => tracing::info!(jobs = n, "expired leases handled"),
            Err(e) => tracing::warn!(error = ?e.body.error.message, "lease reaper pass failed"),
        }
    }
}
