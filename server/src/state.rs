//! The state every handler shares: configuration, the database pool, the
//! file storage, the wake-up hub and the metrics. Handlers, middleware and
//! extractors import it from here; the router (`app`) imports the handlers,
//! never the reverse.

use std::ops::Deref;
use std::sync::Arc;
use std::time::Duration;

use crate::db::Db;
use tokio_util::sync::CancellationToken;

use crate::config::Config;
use crate::hub::Hub;
use crate::metrics::Metrics;
use crate::queue::Queue;
use crate::storage::Storage;

pub struct Shared {
    pub config: Config,
    pub db: Db,
    pub storage: Storage,
    pub hub: Arc<Hub>,
    pub metrics: Metrics,
    /// The enforced worker token (configured, or generated at start).
    pub worker_token: String,
    /// Cancelled when the server stops: long-polls and SSE streams end.
    pub shutdown: CancellationToken,
    /// Serialises model file commits with deletes of unreferenced files
    /// (across servers on Postgres).
    pub model_files: crate::model_lock::ModelFiles,
}

#[derive(Clone)]
pub struct AppState(pub Arc<Shared>);

impl Deref for AppState {
    type Target = Shared;
    fn deref(&self) -> &Shared {
        &self.0
    }
}

impl AppState {
    pub fn queue(&self) -> Queue<'_> {
        Queue {
            db: &self.db,
            hub: &self.hub,
            lease: self.config.lease,
            max_attempts: self.config.max_attempts,
            max_releases: self.config.queue.max_releases,
            log_lines_per_minute: self.config.queue.log_lines_per_minute,
        }
    }

    /// Heartbeats six times per lease (10 s for the default 60 s).
    pub fn heartbeat_interval(&self) -> Duration {
        (self.config.lease / 6).max(Duration::from_millis(200))
    }
}
