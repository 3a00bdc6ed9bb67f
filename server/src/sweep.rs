//! Removes stored artifact objects that no database row names: a version
//! left by a crash between its upload and the row's commit, or an old
//! version whose delete after a replace did not happen. Objects younger
//! than [`ORPHAN_MIN_AGE_MS`] are kept: their upload may still be committing
//! (on this server or another that shares the store).

use std::collections::{BTreeMap, HashSet};

use crate::db::Db;
use uuid::Uuid;

use crate::artifact_store;
use crate::blob_store::StoredObject;
use crate::db::now_ms;
use crate::error::ApiError;
use crate::storage::Storage;

/// A day: far longer than any upload's way from store to commit.
pub const ORPHAN_MIN_AGE_MS: i64 = 24 * 3600 * 1000;

/// One pass over `jobs/`; the number of objects removed.
pub async fn orphans(storage: &Storage, db: &Db) -> Result<u64, ApiError> {
    let objects = storage
        .store()
        .list("jobs")
        .await
        .map_err(|e| ApiError::internal("listing stored artifacts", e))?;
    let cutoff = now_ms() - ORPHAN_MIN_AGE_MS;
    let mut removed = 0;
    for (job, objects) in by_job(objects) {
        let named: HashSet<String> = artifact_store::object_keys(db, job)
            .await?
            .into_iter()
            .collect();
        for o in objects {
            if o.modified_ms < cutoff && !named.contains(&o.key) {
                storage
                    .store()
                    .delete(&o.key)
                    .await
                    .map_err(|e| ApiError::internal("removing an orphaned artifact", e))?;
                tracing::info!(key = %o.key, "removed an artifact object no row names");
                removed += 1;
            }
        }
    }
    Ok(removed)
}

/// Objects under `jobs/<uuid>/`, grouped by job; others are not ours to judge.
fn by_job(objects: Vec<StoredObject>) -> BTreeMap<Uuid, Vec<StoredObject>> {
    let mut jobs: BTreeMap<Uuid, Vec<StoredObject>> = BTreeMap::new();
    for o in objects {
        let job = o
            .key
            .strip_prefix("jobs/")
            .and_then(|k| k.split('/').next())
            .and_then(|id| id.parse::<Uuid>().ok());
        if let Some(job) = job {
            jobs.entry(job).or_default().push(o);
        }
    }
    jobs
}
