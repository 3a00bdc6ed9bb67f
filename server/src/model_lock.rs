//! The lock that serialises committing a model's file (an upload) with
//! removing a file no live model uses (a delete), so an upload never ends
//! with a row whose file a delete just removed, and two uploads of one file
//! never both become new models.
//!
//! Within one server a mutex does it. With Postgres several servers share
//! the rows and the files, so the lock is also a transaction-level advisory
//! lock keyed by the file's sha256, held on its own connection until the
//! guard goes.

use sqlx::{Postgres, Transaction};
use tokio::sync::{Mutex, MutexGuard};

use crate::db::Db;

/// One per server (in its `AppState`).
#[derive(Default)]
pub struct ModelFiles {
    local: Mutex<()>,
}

/// Held while a model's file and row change together; see [`ModelFiles::lock`].
pub struct ModelFilesGuard<'a> {
    _local: MutexGuard<'a, ()>,
    shared: Option<Transaction<'static, Postgres>>,
}

impl ModelFiles {
    /// Waits for the file of `sha256` (hex) to be free on this server and,
    /// with Postgres, on every server of the database.
    pub async fn lock(&self, db: &Db, sha256: &str) -> sqlx::Result<ModelFilesGuard<'_>> {
        let local = self.local.lock().await;
        let shared = match db {
            Db::Sqlite(_) => None,
            Db::Postgres(pool) => {
                let mut tx = pool.begin().await?;
                sqlx::query("SELECT pg_advisory_xact_lock($1)")
                    .bind(lock_key(sha256))
                    .execute(&mut *tx)
                    .await?;
                Some(tx)
            }
        };
        Ok(ModelFilesGuard {
            _local: local,
            shared,
        })
    }
}

impl ModelFilesGuard<'_> {
    /// Releases the lock now (dropping the guard releases it too, a moment later).
    pub async fn release(mut self) {
        if let Some(tx) = self.shared.take()
            && let Err(e) = tx.commit().await
        {
            // The connection is gone, and the lock with it.
            tracing::warn!(error = %e, "releasing a model file lock");
        }
    }
}

impl Drop for ModelFilesGuard<'_> {
    fn drop(&mut self) {
        // An early return or a client gone mid-request: end the lock's
        // transaction on the runtime (a dropped sqlx transaction only queues
        // its rollback until the connection is next used).
        if let Some(tx) = self.shared.take()
            && let Ok(rt) = tokio::runtime::Handle::try_current()
        {
            rt.spawn(async move {
                if let Err(e) = tx.commit().await {
                    tracing::warn!(error = %e, "releasing a model file lock");
                }
            });
        }
    }
}

/// The advisory lock's key: the first 64 bits of the sha256 (a collision
/// only serialises two unrelated uploads).
fn lock_key(sha256: &str) -> i64 {
    let prefix = sha256.get(..16).unwrap_or(sha256);
    u64::from_str_radix(prefix, 16).unwrap_or_else(|_| fnv1a(sha256.as_bytes())) as i64
}

fn fnv1a(bytes: &[u8]) -> u64 {
    bytes.iter().fold(0xcbf2_9ce4_8422_2325, |h, &b| {
        (h ^ u64::from(b)).wrapping_mul(0x0100_0000_01b3)
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn keys_come_from_the_hash_prefix() {
        let sha = "ffffffffffffffff0123456789abcdef0123456789abcdef0123456789abcdef";
        assert_eq!(lock_key(sha), -1);
        assert_eq!(lock_key(&"0".repeat(64)), 0);
        assert_ne!(lock_key("not hex"), lock_key("not hex either"));
    }
}
