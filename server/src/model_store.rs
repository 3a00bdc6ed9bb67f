//! Rows of the `models` table.

use aerosph_api::{BBox, Model, StlFormat, Units};
use sqlx::AssertSqlSafe;
use uuid::Uuid;

use crate::db::{Db, on_db, on_tx, to_time};
use crate::error::ApiError;

pub const MODEL_COLUMNS: &str = "id, name, units, format, triangles, degenerate_triangles, \
     bbox_min_x, bbox_min_y, bbox_min_z, bbox_max_x, bbox_max_y, bbox_max_z, sha256, bytes, \
     watertight, open_edges, volume_m3, created_at, warnings";

#[derive(Debug, Clone, sqlx::FromRow)]
pub struct ModelRow {
    pub id: String,
    pub name: String,
    pub units: String,
    pub format: String,
    pub triangles: i64,
    pub degenerate_triangles: i64,
    pub bbox_min_x: f64,
    pub bbox_min_y: f64,
    pub bbox_min_z: f64,
    pub bbox_max_x: f64,
    pub bbox_max_y: f64,
    pub bbox_max_z: f64,
    pub sha256: String,
    pub bytes: i64,
    pub watertight: bool,
    pub open_edges: i64,
    pub volume_m3: Option<f64>,
    pub created_at: i64,
    /// JSON list of `Warning`s; null on models stored before they existed.
    pub warnings: Option<String>,
}

fn corrupt(what: &str, e: impl std::fmt::Display) -> ApiError {
    ApiError::internal(&format!("reading a stored model's {what}"), e)
}

impl ModelRow {
    pub fn to_api(&self) -> Result<Model, ApiError> {
        Ok(Model {
            id: self.id.parse().map_err(|e| corrupt("id", e))?,
            name: self.name.clone(),
            units: self
                .units
                .parse::<Units>()
                .map_err(|e| corrupt("units", e))?,
            format: self
                .format
                .parse::<StlFormat>()
                .map_err(|e| corrupt("format", e))?,
            triangles: self.triangles.max(0) as u64,
            degenerate_triangles: self.degenerate_triangles.max(0) as u64,
            bbox: BBox {
                min: [self.bbox_min_x, self.bbox_min_y, self.bbox_min_z],
                max: [self.bbox_max_x, self.bbox_max_y, self.bbox_max_z],
            },
            sha256: self.sha256.clone(),
            bytes: self.bytes.max(0) as u64,
            watertight: self.watertight,
            open_edges: self.open_edges.max(0) as u64,
            volume_m3: self.volume_m3,
            created_at: to_time(self.created_at),
            warnings: match &self.warnings {
                Some(w) => serde_json::from_str(w).map_err(|e| corrupt("warnings", e))?,
                None => Vec::new(),
            },
        })
    }
}

/// A model that has not been deleted.
pub async fn get(db: &Db, id: Uuid) -> Result<Option<ModelRow>, ApiError> {
    let sql = format!("SELECT {MODEL_COLUMNS} FROM models WHERE id = $1 AND deleted_at IS NULL");
    Ok(on_db!(db, p => sqlx::query_as(AssertSqlSafe(sql))
        .bind(id.to_string())
        .fetch_optional(p)
        .await)?)
}

/// Any model, deleted or not (jobs keep naming theirs).
pub async fn get_any(db: &Db, id: &str) -> Result<Option<ModelRow>, ApiError> {
    let sql = format!("SELECT {MODEL_COLUMNS} FROM models WHERE id = $1");
    Ok(on_db!(db, p => sqlx::query_as(AssertSqlSafe(sql))
        .bind(id)
        .fetch_optional(p)
        .await)?)
}

pub async fn insert(db: &Db, m: &Model) -> Result<(), ApiError> {
    let warnings = serde_json::to_string(&m.warnings)
        .map_err(|e| ApiError::internal("encoding a model's warnings", e))?;
    let sql = "INSERT INTO models (id, name, units, format, triangles, degenerate_triangles, \
         bbox_min_x, bbox_min_y, bbox_min_z, bbox_max_x, bbox_max_y, bbox_max_z, sha256, bytes, \
         watertight, open_edges, volume_m3, created_at, warnings) \
         VALUES ($1, $2, $3, $4, $5, $6, $7, $8, $9, $10, $11, $12, $13, $14, $15, $16, $17, $18, $19)";
    on_db!(db, p => sqlx::query(sql)
    .bind(m.id.to_string())
    .bind(&m.name)
    .bind(m.units.as_str())
    .bind(m.format.as_str())
    .bind(m.triangles as i64)
    .bind(m.degenerate_triangles as i64)
    .bind(m.bbox.min[0])
    .bind(m.bbox.min[1])
    .bind(m.bbox.min[2])
    .bind(m.bbox.max[0])
    .bind(m.bbox.max[1])
    .bind(m.bbox.max[2])
    .bind(&m.sha256)
    .bind(m.bytes as i64)
    .bind(m.watertight)
    .bind(m.open_edges as i64)
    .bind(m.volume_m3)
    .bind(crate::db::ms(m.created_at))
    .bind(&warnings)
    .execute(p)
    .await
    .map(|r| r.rows_affected()))?;
    Ok(())
}

/// The oldest live model stored from the same bytes with the same units
/// (an upload of it again is that model, not a copy).
pub async fn find_live_copy(
    db: &Db,
    sha256: &str,
    units: Units,
) -> Result<Option<ModelRow>, ApiError> {
    let sql = format!(
        "SELECT {MODEL_COLUMNS} FROM models WHERE sha256 = $1 AND units = $2 \
         AND deleted_at IS NULL ORDER BY id LIMIT 1"
    );
    Ok(on_db!(db, p => sqlx::query_as(AssertSqlSafe(sql))
        .bind(sha256)
        .bind(units.as_str())
        .fetch_optional(p)
        .await)?)
}

/// Every model not deleted, newest first.
pub async fn list_live(db: &Db) -> Result<Vec<ModelRow>, ApiError> {
    let sql =
        format!("SELECT {MODEL_COLUMNS} FROM models WHERE deleted_at IS NULL ORDER BY id DESC");
    Ok(on_db!(db, p => sqlx::query_as(AssertSqlSafe(sql)).fetch_all(p).await)?)
}

/// Marks model `id` deleted unless a queued or running job uses it; `false`
/// when it is in use. The model's row is locked first (a submit holds it
/// shared while it inserts its job), so the check below sees every job
/// committed before it and none can be added until this commits.
pub async fn mark_deleted(db: &Db, id: &str) -> Result<bool, ApiError> {
    let mut tx = db.begin().await?;
    let lock = format!("SELECT id FROM models WHERE id = $1{}", tx.for_update());
    let update = "UPDATE models SET deleted_at = $1 WHERE id = $2 AND deleted_at IS NULL \
         AND NOT EXISTS (SELECT 1 FROM jobs WHERE jobs.model_id = models.id \
         AND jobs.state IN ('queued', 'running'))";
    // SQLite skips the lock: its one writer makes the UPDATE atomic, and a
    // read before it could not become a write once another commit landed.
    let locks = tx.locks_rows();
    let deleted = on_tx!(&mut tx, c => {
        if locks {
            sqlx::query(AssertSqlSafe(lock)).bind(id).execute(&mut *c).await?;
        }
        sqlx::query(update)
            .bind(crate::db::now_ms())
            .bind(id)
            .execute(&mut *c)
            .await?
            .rows_affected()
            > 0
    });
    tx.commit().await?;
    Ok(deleted)
}

/// Live models stored in the file of this content hash.
pub async fn count_live_with_sha256(db: &Db, sha256: &str) -> Result<i64, ApiError> {
    let sql = "SELECT COUNT(*) FROM models WHERE sha256 = $1 AND deleted_at IS NULL";
    let (n,): (i64,) = on_db!(db, p => sqlx::query_as(sql).bind(sha256).fetch_one(p).await)?;
    Ok(n)
}

/// Bytes of the live models' files (each stored file counted once).
pub async fn stored_bytes(db: &Db) -> Result<i64, ApiError> {
    // The cast: Postgres sums BIGINTs as NUMERIC.
    let sql = "SELECT CAST(COALESCE(SUM(bytes), 0) AS BIGINT) FROM (SELECT sha256, \
         MAX(bytes) AS bytes FROM models WHERE deleted_at IS NULL GROUP BY sha256) AS files";
    let (bytes,): (i64,) = on_db!(db, p => sqlx::query_as(sql).fetch_one(p).await)?;
    Ok(bytes)
}
