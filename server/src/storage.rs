//! The server's file side: received uploads (`temp_file`), the store they
//! go to (`blob_store`: local folder or S3), the keys of models and
//! artifacts in it, and the bound on uploads validated at once.
//!
//! Artifact objects are versioned (`jobs/<job>/<name>@<version>`): a replace
//! writes a new object, the database row is switched to it in one
//! transaction, and only then is the old object deleted, so a crash at any
//! point leaves the row naming a complete object whose size and SHA-256 it
//! records. Objects no row names are swept (`sweep`).

use std::path::{Path, PathBuf};
use std::sync::Arc;

use futures::{Stream, StreamExt};
use tokio::io::AsyncWriteExt;
use tokio::sync::{OwnedSemaphorePermit, Semaphore};
use uuid::Uuid;

use crate::blob_store::{self, BlobStore, StoreError};
use crate::config::StorageConfig;
use crate::temp_file::{TempDir, io_err};

pub use crate::temp_file::{TempFile, UploadError};

#[derive(Debug, Clone)]
pub struct Storage {
    tmp: TempDir,
    store: Arc<dyn BlobStore>,
    /// Permits of STL uploads in flight (each validation holds an edge list).
    uploads: Arc<Semaphore>,
}

impl Storage {
    /// Opens the store `cfg` names and clears temp files a previous run left.
    pub async fn open(data_dir: &Path, cfg: &StorageConfig) -> anyhow::Result<Storage> {
        let tmp = TempDir::open(data_dir.join("tmp")).await?;
        let store = blob_store::open(cfg.object_store_url.as_deref(), data_dir)?;
        Ok(Storage {
            tmp,
            store,
            uploads: Arc::new(Semaphore::new(cfg.max_concurrent_uploads.max(1))),
        })
    }

    pub fn store(&self) -> &dyn BlobStore {
        self.store.as_ref()
    }

    /// Content-addressed key of a model file.
    pub fn model_key(sha256: &str) -> String {
        format!("models/{sha256}.stl")
    }

    /// Prefix of every object of job `job` (its artifacts, all versions).
    pub fn job_prefix(job: Uuid) -> String {
        format!("jobs/{job}")
    }

    /// A fresh key for a new version of artifact `name` (which passed
    /// `validate_artifact_name`, so it has no `@`).
    pub fn new_artifact_key(job: Uuid, name: &str) -> String {
        format!(
            "{}/{name}@{}",
            Self::job_prefix(job),
            Uuid::now_v7().simple()
        )
    }

    /// One STL upload may proceed (`None`: too many are in flight).
    pub fn try_upload_permit(&self) -> Option<OwnedSemaphorePermit> {
        self.uploads.clone().try_acquire_owned().ok()
    }

    /// Streams `body` into a new temp file, hashing on the way; at most `limit` bytes.
    pub async fn receive<S, E>(&self, body: S, limit: u64) -> Result<TempFile, UploadError>
    where
        S: Stream<Item = Result<bytes::Bytes, E>>,
        E: std::error::Error + 'static,
    {
        self.tmp.receive(body, limit).await
    }

    pub async fn put_file(&self, key: &str, file: TempFile) -> Result<(), StoreError> {
        self.store.put_file(key, file).await
    }

    /// The object as a file here: itself for the local store, else a temp
    /// copy (removed when the returned value drops).
    pub async fn local_copy(&self, key: &str) -> Result<LocalCopy, StoreError> {
        if let Some(path) = self.store.local_path(key) {
            return Ok(LocalCopy { path, _tmp: None });
        }
        let len = self.store.size(key).await?;
        let mut body = self.store.read(key, 0..len).await?;
        let io = |e: UploadError| StoreError::Io {
            context: format!("copying {key} to a temp file"),
            source: std::io::Error::other(e),
        };
        let (tmp, file) = self.tmp.create().await.map_err(io)?;
        let mut out = tokio::io::BufWriter::with_capacity(1 << 20, file);
        while let Some(chunk) = body.next().await {
            out.write_all(&chunk?)
                .await
                .map_err(io_err(tmp.path()))
                .map_err(io)?;
        }
        out.flush().await.map_err(io_err(tmp.path())).map_err(io)?;
        Ok(LocalCopy {
            path: tmp.path().to_path_buf(),
            _tmp: Some(tmp),
        })
    }
}

/// A stored object readable as a plain file for as long as this lives.
#[derive(Debug)]
pub struct LocalCopy {
    pub path: PathBuf,
    _tmp: Option<TempFile>,
}
