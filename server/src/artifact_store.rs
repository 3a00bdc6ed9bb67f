//! Rows of the `artifacts` table: what a job's worker uploaded, by name.

use aerosph_api::ArtifactInfo;
use uuid::Uuid;

use crate::db::{Db, Tx, on_db, on_tx, to_time};
use crate::error::ApiError;

#[derive(Debug, Clone, sqlx::FromRow)]
pub struct ArtifactRow {
    pub name: String,
    pub bytes: i64,
    pub sha256: String,
    pub content_type: String,
    pub created_at: i64,
}

impl ArtifactRow {
    pub fn to_api(&self) -> ArtifactInfo {
        ArtifactInfo {
            name: self.name.clone(),
            bytes: self.bytes.max(0) as u64,
            sha256: self.sha256.clone(),
            content_type: self.content_type.clone(),
            created_at: to_time(self.created_at),
        }
    }
}

/// A job's artifacts, by name.
pub async fn list(db: &Db, job: Uuid) -> Result<Vec<ArtifactRow>, ApiError> {
    let sql = "SELECT name, bytes, sha256, content_type, created_at FROM artifacts \
               WHERE job_id = $1 ORDER BY name";
    Ok(on_db!(db, p => sqlx::query_as(sql).bind(job.to_string()).fetch_all(p).await)?)
}

pub async fn get(db: &Db, job: Uuid, name: &str) -> Result<Option<ArtifactRow>, ApiError> {
    let sql = "SELECT name, bytes, sha256, content_type, created_at FROM artifacts \
               WHERE job_id = $1 AND name = $2";
    Ok(on_db!(db, p => sqlx::query_as(sql)
        .bind(job.to_string())
        .bind(name)
        .fetch_optional(p)
        .await)?)
}

/// Inserts or replaces `info` inside the caller's transaction; `true` when
/// an artifact of that name existed.
pub async fn upsert(
    tx: &mut Tx,
    job: Uuid,
    info: &ArtifactInfo,
    now_ms: i64,
) -> Result<bool, ApiError> {
    let count = "SELECT COUNT(*) FROM artifacts WHERE job_id = $1 AND name = $2";
    let upsert = "INSERT INTO artifacts (job_id, name, bytes, sha256, content_type, created_at) \
         VALUES ($1, $2, $3, $4, $5, $6) ON CONFLICT (job_id, name) DO UPDATE SET \
         bytes = excluded.bytes, sha256 = excluded.sha256, \
         content_type = excluded.content_type, created_at = excluded.created_at";
    let existed: i64 = on_tx!(tx, c => {
        let (existed,): (i64,) = sqlx::query_as(count)
            .bind(job.to_string())
            .bind(&info.name)
            .fetch_one(&mut *c)
            .await?;
        sqlx::query(upsert)
            .bind(job.to_string())
            .bind(&info.name)
            .bind(info.bytes as i64)
            .bind(&info.sha256)
            .bind(&info.content_type)
            .bind(now_ms)
            .execute(&mut *c)
            .await?;
        existed
    });
    Ok(existed > 0)
}

/// Deletes every artifact row of `job` inside the caller's transaction
/// (retention; the files are deleted after it commits).
pub async fn delete_all(tx: &mut Tx, job: Uuid) -> Result<u64, ApiError> {
    let sql = "DELETE FROM artifacts WHERE job_id = $1";
    Ok(on_tx!(tx, c => sqlx::query(sql)
        .bind(job.to_string())
        .execute(c)
        .await
        .map(|r| r.rows_affected()))?)
}

/// Bytes of every stored artifact.
pub async fn stored_bytes(db: &Db) -> Result<i64, ApiError> {
    // The cast: Postgres sums BIGINTs as NUMERIC.
    let sql = "SELECT CAST(COALESCE(SUM(bytes), 0) AS BIGINT) FROM artifacts";
    let (bytes,): (i64,) = on_db!(db, p => sqlx::query_as(sql).fetch_one(p).await)?;
    Ok(bytes)
}
