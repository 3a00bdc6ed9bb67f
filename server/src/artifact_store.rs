//! Rows of the `artifacts` table: what a job's worker uploaded, by name.

use aerosph_api::ArtifactInfo;
use sqlx::{SqliteConnection, SqlitePool};
use uuid::Uuid;

use crate::db::to_time;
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
pub async fn list(db: &SqlitePool, job: Uuid) -> Result<Vec<ArtifactRow>, ApiError> {
    Ok(sqlx::query_as(
        "SELECT name, bytes, sha256, content_type, created_at FROM artifacts WHERE job_id = $1 ORDER BY name",
    )
    .bind(job.to_string())
    .fetch_all(db)
    .await?)
}

pub async fn get(db: &SqlitePool, job: Uuid, name: &str) -> Result<Option<ArtifactRow>, ApiError> {
    Ok(sqlx::query_as(
        "SELECT name, bytes, sha256, content_type, created_at FROM artifacts WHERE job_id = $1 AND name = $2",
    )
    .bind(job.to_string())
    .bind(name)
    .fetch_optional(db)
    .await?)
}

/// Inserts or replaces `info` inside the caller's transaction; `true` when
/// an artifact of that name existed.
pub async fn upsert(
    conn: &mut SqliteConnection,
    job: Uuid,
    info: &ArtifactInfo,
    now_ms: i64,
) -> Result<bool, ApiError> {
    let (existed,): (i64,) =
        sqlx::query_as("SELECT COUNT(*) FROM artifacts WHERE job_id = $1 AND name = $2")
            .bind(job.to_string())
            .bind(&info.name)
            .fetch_one(&mut *conn)
            .await?;
    sqlx::query(
        "INSERT INTO artifacts (job_id, name, bytes, sha256, content_type, created_at) \
         VALUES ($1, $2, $3, $4, $5, $6) ON CONFLICT (job_id, name) DO UPDATE SET \
         bytes = excluded.bytes, sha256 = excluded.sha256, \
         content_type = excluded.content_type, created_at = excluded.created_at",
    )
    .bind(job.to_string())
    .bind(&info.name)
    .bind(info.bytes as i64)
    .bind(&info.sha256)
    .bind(&info.content_type)
    .bind(now_ms)
    .execute(&mut *conn)
    .await?;
    Ok(existed > 0)
}

/// Deletes every artifact row of `job` inside the caller's transaction
/// (retention; the files are deleted after it commits).
pub async fn delete_all(conn: &mut SqliteConnection, job: Uuid) -> Result<u64, ApiError> {
    let r = sqlx::query("DELETE FROM artifacts WHERE job_id = $1")
        .bind(job.to_string())
        .execute(conn)
        .await?;
    Ok(r.rows_affected())
}

/// Bytes of every stored artifact.
pub async fn stored_bytes(db: &SqlitePool) -> Result<i64, ApiError> {
    let (bytes,): (i64,) = sqlx::query_as("SELECT COALESCE(SUM(bytes), 0) FROM artifacts")
        .fetch_one(db)
        .await?;
    Ok(bytes)
}
