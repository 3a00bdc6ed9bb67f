//! Rows of `comparisons`: a device comparison and its two jobs, created in
//! one transaction through `queue::insert_queued` (the insert `submit`
//! uses). A comparison has no transitions of its own: its state and answer
//! are read from the two jobs (`comparison_answer`).

use sqlx::AssertSqlSafe;
use uuid::Uuid;

use crate::db::{Db, on_db, on_tx};
use crate::error::ApiError;
use crate::job_store::JobRow;
use crate::queue::{NewJob, insert_queued};

const COLUMNS: &str = "id, model_id, name, with_job_id, without_job_id, created_at";

#[derive(Debug, Clone, sqlx::FromRow)]
pub struct ComparisonRow {
    pub id: String,
    pub model_id: String,
    pub name: Option<String>,
    pub with_job_id: String,
    pub without_job_id: String,
    pub created_at: i64,
}

pub fn corrupt(what: &str, e: impl std::fmt::Display) -> ApiError {
    ApiError::internal(&format!("reading a stored comparison's {what}"), e)
}

/// A new comparison: the scenario with its devices and without.
pub struct NewComparison<'a> {
    pub id: Uuid,
    pub name: Option<&'a str>,
    pub with_devices: NewJob<'a>,
    pub without_devices: NewJob<'a>,
}

/// Creates both jobs and the comparison in one transaction; `None` when
/// the model does not exist or was deleted (nothing is created).
pub async fn create(
    db: &Db,
    c: &NewComparison<'_>,
    now: i64,
) -> Result<Option<ComparisonRow>, ApiError> {
    let mut tx = db.begin().await?;
    let mut ids = Vec::with_capacity(2);
    for job in [&c.with_devices, &c.without_devices] {
        match insert_queued(&mut tx, job, now).await? {
            Some(row) => ids.push(row.id),
            None => {
                tx.rollback().await?;
                return Ok(None);
            }
        }
    }
    let sql = format!(
        "INSERT INTO comparisons (id, model_id, name, with_job_id, without_job_id, created_at) \
         VALUES ($1, $2, $3, $4, $5, $6) RETURNING {COLUMNS}"
    );
    let row: ComparisonRow = on_tx!(&mut tx, t => sqlx::query_as(AssertSqlSafe(sql))
        .bind(c.id.to_string())
        .bind(c.with_devices.scenario.model_id.to_string())
        .bind(c.name)
        .bind(&ids[0])
        .bind(&ids[1])
        .bind(now)
        .fetch_one(t)
        .await)?;
    tx.commit().await?;
    Ok(Some(row))
}

pub async fn get(db: &Db, id: Uuid) -> Result<Option<ComparisonRow>, ApiError> {
    let sql = format!("SELECT {COLUMNS} FROM comparisons WHERE id = $1");
    Ok(on_db!(db, p => sqlx::query_as(AssertSqlSafe(sql))
        .bind(id.to_string())
        .fetch_optional(p)
        .await)?)
}

/// Newest first, optionally of one model; one row more than `limit` when
/// another page exists.
pub async fn list(
    db: &Db,
    model_id: Option<Uuid>,
    before: Option<Uuid>,
    limit: u32,
) -> Result<Vec<ComparisonRow>, ApiError> {
    Ok(on_db!(db, p => {
        let mut q =
            sqlx::QueryBuilder::new(format!("SELECT {COLUMNS} FROM comparisons WHERE 1 = 1"));
        if let Some(m) = model_id {
            q.push(" AND model_id = ").push_bind(m.to_string());
        }
        if let Some(c) = before {
            q.push(" AND id < ").push_bind(c.to_string());
        }
        q.push(" ORDER BY id DESC LIMIT ").push_bind(i64::from(limit) + 1);
        q.build_query_as().fetch_all(p).await
    })?)
}

/// The comparison's two jobs: (with devices, without).
pub async fn jobs(db: &Db, row: &ComparisonRow) -> Result<(JobRow, JobRow), ApiError> {
    let mut out = Vec::with_capacity(2);
    for id in [&row.with_job_id, &row.without_job_id] {
        let uuid: Uuid = id.parse().map_err(|e| corrupt("job id", e))?;
        let job = crate::job_store::get(db, uuid)
            .await?
            .ok_or_else(|| corrupt("job", format!("job {id} is missing")))?;
        out.push(job);
    }
    let without = out.pop().ok_or_else(|| corrupt("jobs", "none"))?;
    let with = out.pop().ok_or_else(|| corrupt("jobs", "none"))?;
    Ok((with, without))
}
