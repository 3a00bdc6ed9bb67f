//! Rows of the `checkpoints` table: a job's latest checkpoint (artifact
//! name, simulated time and step), which a re-claim answers as `resume`.

use aerosph_api::Resume;
use uuid::Uuid;

use crate::db::{Db, now_ms, on_db};
use crate::error::ApiError;

/// Records the checkpoint the lease holder just uploaded; `false` (nothing
/// changed) when `lease_token` no longer holds the running job.
pub async fn record(
    db: &Db,
    job: Uuid,
    lease_token: &str,
    resume: &Resume,
) -> Result<bool, ApiError> {
    let sql = "INSERT INTO checkpoints (job_id, artifact, sim_time_s, step, updated_at) \
         SELECT id, $3, $4, $5, $6 FROM jobs \
         WHERE id = $1 AND state = 'running' AND lease_token = $2 \
         ON CONFLICT (job_id) DO UPDATE SET artifact = excluded.artifact, \
         sim_time_s = excluded.sim_time_s, step = excluded.step, updated_at = excluded.updated_at";
    let done = on_db!(db, p => sqlx::query(sql)
        .bind(job.to_string())
        .bind(lease_token)
        .bind(&resume.artifact)
        .bind(resume.sim_time_s)
        .bind(resume.step as i64)
        .bind(now_ms())
        .execute(p)
        .await
        .map(|r| r.rows_affected()))?;
    Ok(done > 0)
}

/// The job's latest checkpoint, while its artifact is stored.
pub async fn latest(db: &Db, job: Uuid) -> Result<Option<Resume>, ApiError> {
    let sql = "SELECT c.artifact, c.sim_time_s, c.step FROM checkpoints c \
         JOIN artifacts a ON a.job_id = c.job_id AND a.name = c.artifact \
         WHERE c.job_id = $1";
    let row: Option<(String, f64, i64)> = on_db!(db, p => sqlx::query_as(sql)
        .bind(job.to_string())
        .fetch_optional(p)
        .await)?;
    Ok(row.map(|(artifact, sim_time_s, step)| Resume {
        artifact,
        sim_time_s,
        step: step.max(0) as u64,
    }))
}
