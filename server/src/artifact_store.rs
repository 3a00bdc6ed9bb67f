//! Rows of the `artifacts` table: what a job's worker uploaded, by name, and
//! the stored object that holds each one's bytes.

use aerosph_api::ArtifactInfo;
use sqlx::AssertSqlSafe;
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
    /// Set on every row (migration 0003 filled in the older ones).
    pub object_key: Option<String>,
}

const COLUMNS: &str = "name, bytes, sha256, content_type, created_at, object_key";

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

    /// The stored object of this row.
    pub fn key(&self, job: Uuid) -> String {
        self.object_key
            .clone()
            .unwrap_or_else(|| format!("jobs/{job}/{}", self.name))
    }
}

/// A job's artifacts, by name.
pub async fn list(db: &Db, job: Uuid) -> Result<Vec<ArtifactRow>, ApiError> {
    let sql = format!("SELECT {COLUMNS} FROM artifacts WHERE job_id = $1 ORDER BY name");
    Ok(on_db!(db, p => sqlx::query_as(AssertSqlSafe(sql))
        .bind(job.to_string())
        .fetch_all(p)
        .await)?)
}

pub async fn get(db: &Db, job: Uuid, name: &str) -> Result<Option<ArtifactRow>, ApiError> {
    let sql = format!("SELECT {COLUMNS} FROM artifacts WHERE job_id = $1 AND name = $2");
    Ok(on_db!(db, p => sqlx::query_as(AssertSqlSafe(sql))
        .bind(job.to_string())
        .bind(name)
        .fetch_optional(p)
        .await)?)
}

/// An artifact of the job that `name` would nest in or under (`a/b` and
/// `a/b/c`): names are paths, so a name cannot be both a file and a folder.
pub async fn nesting_name(tx: &mut Tx, job: Uuid, name: &str) -> Result<Option<String>, ApiError> {
    let sql = "SELECT name FROM artifacts WHERE job_id = $1 AND \
         (substr(name, 1, length($2) + 1) = $2 || '/' OR substr($2, 1, length(name) + 1) = name || '/') \
         LIMIT 1";
    let row: Option<(String,)> = on_tx!(tx, c => sqlx::query_as(sql)
        .bind(job.to_string())
        .bind(name)
        .fetch_optional(c)
        .await)?;
    Ok(row.map(|(n,)| n))
}

/// The cast: Postgres sums BIGINTs as NUMERIC.
const BYTES_BESIDES: &str = "SELECT CAST(COALESCE(SUM(bytes), 0) AS BIGINT) FROM artifacts \
     WHERE job_id = $1 AND name <> $2";

/// Bytes of the job's artifacts other than `name` (which an upload replaces).
pub async fn bytes_besides(db: &Db, job: Uuid, name: &str) -> Result<u64, ApiError> {
    let (bytes,): (i64,) = on_db!(db, p => sqlx::query_as(BYTES_BESIDES)
        .bind(job.to_string())
        .bind(name)
        .fetch_one(p)
        .await)?;
    Ok(bytes.max(0) as u64)
}

/// The same inside the caller's transaction.
pub async fn bytes_besides_in(tx: &mut Tx, job: Uuid, name: &str) -> Result<u64, ApiError> {
    let (bytes,): (i64,) = on_tx!(tx, c => sqlx::query_as(BYTES_BESIDES)
        .bind(job.to_string())
        .bind(name)
        .fetch_one(c)
        .await)?;
    Ok(bytes.max(0) as u64)
}

/// Inserts or replaces `info`, stored in object `key`, inside the caller's
/// transaction; the object the replaced row named, if there was one.
pub async fn upsert(
    tx: &mut Tx,
    job: Uuid,
    info: &ArtifactInfo,
    key: &str,
    now_ms: i64,
) -> Result<Option<String>, ApiError> {
    let read = format!("SELECT {COLUMNS} FROM artifacts WHERE job_id = $1 AND name = $2");
    let write = "INSERT INTO artifacts (job_id, name, bytes, sha256, content_type, created_at, \
         object_key) VALUES ($1, $2, $3, $4, $5, $6, $7) ON CONFLICT (job_id, name) DO UPDATE SET \
         bytes = excluded.bytes, sha256 = excluded.sha256, \
         content_type = excluded.content_type, created_at = excluded.created_at, \
         object_key = excluded.object_key";
    let old: Option<ArtifactRow> = on_tx!(tx, c => {
        let old: Option<ArtifactRow> = sqlx::query_as(AssertSqlSafe(read))
            .bind(job.to_string())
            .bind(&info.name)
            .fetch_optional(&mut *c)
            .await?;
        sqlx::query(write)
            .bind(job.to_string())
            .bind(&info.name)
            .bind(info.bytes as i64)
            .bind(&info.sha256)
            .bind(&info.content_type)
            .bind(now_ms)
            .bind(key)
            .execute(&mut *c)
            .await?;
        old
    });
    Ok(old.map(|r| r.key(job)))
}

/// The objects the job's rows name.
pub async fn object_keys(db: &Db, job: Uuid) -> Result<Vec<String>, ApiError> {
    Ok(list(db, job).await?.iter().map(|r| r.key(job)).collect())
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
