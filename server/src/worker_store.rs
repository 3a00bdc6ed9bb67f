//! Rows of the `workers` table: who claimed or heartbeated when, with the
//! devices it offered (for `/metrics`' live-worker gauge); and of the
//! `worker_backends` table: per backend of a worker, its memory and latest
//! measured rate (for the estimates).

use aerosph_api::{BackendCapacity, Device, DeviceInfo, MeasuredRate};
use uuid::Uuid;

use crate::db::{Db, now_ms, on_db};
use crate::error::ApiError;

/// Records a worker's claim: the devices it can run and its hardware.
pub async fn seen(
    db: &Db,
    worker_id: &str,
    devices: &[Device],
    info: Option<&DeviceInfo>,
) -> Result<(), ApiError> {
    let devices: Vec<&str> = devices.iter().map(|b| b.as_str()).collect();
    let info = match info {
        Some(d) => {
            Some(serde_json::to_string(d).map_err(|e| ApiError::internal("encoding a device", e))?)
        }
        None => None,
    };
    let sql = "INSERT INTO workers (id, backends, device, last_seen_at) VALUES ($1, $2, $3, $4) \
         ON CONFLICT (id) DO UPDATE SET backends = excluded.backends, device = excluded.device, \
         last_seen_at = excluded.last_seen_at";
    let devices = devices.join(",");
    on_db!(db, p => sqlx::query(sql)
        .bind(worker_id)
        .bind(&devices)
        .bind(&info)
        .bind(now_ms())
        .execute(p)
        .await
        .map(|r| r.rows_affected()))?;
    Ok(())
}

/// Marks the worker holding `job` as seen now (after a heartbeat).
pub async fn seen_on(db: &Db, job: Uuid) -> Result<(), ApiError> {
    let sql = "UPDATE workers SET last_seen_at = $1 WHERE id = (SELECT worker_id FROM jobs WHERE id = $2)";
    on_db!(db, p => sqlx::query(sql)
        .bind(now_ms())
        .bind(job.to_string())
        .execute(p)
        .await
        .map(|r| r.rows_affected()))?;
    Ok(())
}

/// Workers seen after `since_ms`.
pub async fn count_seen_since(db: &Db, since_ms: i64) -> Result<i64, ApiError> {
    let sql = "SELECT COUNT(*) FROM workers WHERE last_seen_at > $1";
    let (live,): (i64,) = on_db!(db, p => sqlx::query_as(sql).bind(since_ms).fetch_one(p).await)?;
    Ok(live)
}

/// Rows of `worker_backends` joined to live workers' offers.
#[derive(Debug, Clone, sqlx::FromRow)]
pub struct LiveBackend {
    /// The worker's offered backends, comma-separated (`workers.backends`).
    pub backends: String,
    /// Null where the worker reported nothing for a backend (older workers).
    pub backend: Option<String>,
    pub memory_bytes: Option<i64>,
    pub particle_steps_per_s: Option<f64>,
    pub rate_at: Option<i64>,
}

/// Most backends one worker may report (there are two).
const MAX_REPORTED_BACKENDS: usize = 4;

/// Records what each backend of a claiming worker can hold, and the rate
/// it last measured when it says.
pub async fn record_capacity(
    db: &Db,
    worker_id: &str,
    capacity: &[BackendCapacity],
) -> Result<(), ApiError> {
    let now = now_ms();
    for c in capacity.iter().take(MAX_REPORTED_BACKENDS) {
        if c.backend == Device::Auto {
            continue;
        }
        let rate = c
            .rate
            .filter(|r| r.backend == c.backend && r.is_plausible());
        let sql = "INSERT INTO worker_backends (worker_id, backend, memory_bytes, \
             particle_steps_per_s, rate_particles, rate_at) VALUES ($1, $2, $3, $4, $5, $6) \
             ON CONFLICT (worker_id, backend) DO UPDATE SET memory_bytes = excluded.memory_bytes, \
             particle_steps_per_s = COALESCE(excluded.particle_steps_per_s, worker_backends.particle_steps_per_s), \
             rate_particles = COALESCE(excluded.rate_particles, worker_backends.rate_particles), \
             rate_at = COALESCE(excluded.rate_at, worker_backends.rate_at)";
        on_db!(db, p => sqlx::query(sql)
            .bind(worker_id)
            .bind(c.backend.as_str())
            .bind(c.memory_bytes.map(|m| m.min(i64::MAX as u64) as i64))
            .bind(rate.map(|r| r.particle_steps_per_s))
            .bind(rate.map(|r| r.particles.min(i64::MAX as u64) as i64))
            .bind(rate.map(|_| now))
            .execute(p)
            .await
            .map(|r| r.rows_affected()))?;
    }
    Ok(())
}

/// Records a rate measured by the worker holding `job`.
pub async fn record_rate_on(db: &Db, job: Uuid, rate: &MeasuredRate) -> Result<(), ApiError> {
    if rate.backend == Device::Auto || !rate.is_plausible() {
        return Ok(());
    }
    let sql = "INSERT INTO worker_backends (worker_id, backend, particle_steps_per_s, \
         rate_particles, rate_at) \
         SELECT worker_id, $1, $2, $3, $4 FROM jobs WHERE id = $5 AND worker_id IS NOT NULL \
         ON CONFLICT (worker_id, backend) DO UPDATE SET \
         particle_steps_per_s = excluded.particle_steps_per_s, \
         rate_particles = excluded.rate_particles, rate_at = excluded.rate_at";
    on_db!(db, p => sqlx::query(sql)
        .bind(rate.backend.as_str())
        .bind(rate.particle_steps_per_s)
        .bind(rate.particles.min(i64::MAX as u64) as i64)
        .bind(now_ms())
        .bind(job.to_string())
        .execute(p)
        .await
        .map(|r| r.rows_affected()))?;
    Ok(())
}

/// The offers of the workers seen after `since_ms`, one row per reported
/// backend (one row with a null backend for a worker that reported none).
pub async fn live_backends(db: &Db, since_ms: i64) -> Result<Vec<LiveBackend>, ApiError> {
    let sql = "SELECT w.backends, b.backend, b.memory_bytes, b.particle_steps_per_s, b.rate_at \
         FROM workers w LEFT JOIN worker_backends b ON b.worker_id = w.id \
         WHERE w.last_seen_at > $1";
    Ok(on_db!(db, p => sqlx::query_as(sql).bind(since_ms).fetch_all(p).await)?)
}
