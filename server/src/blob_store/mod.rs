//! Where model files and artifacts live: a key-value store of immutable
//! objects behind one trait, a local folder ([`local::LocalStore`]) or an
//! S3-compatible bucket ([`s3::S3Store`]). Both read, list and delete through
//! `object_store`; they differ in how a received temp file gets in.
//!
//! Keys are `/`-separated (`models/<sha256>.stl`, `jobs/<job>/<name>@<version>`);
//! an object is never rewritten in place, so a reader never sees a mix.

pub mod local;
pub mod s3;

use std::ops::Range;
use std::sync::Arc;

use futures::stream::{BoxStream, StreamExt, TryStreamExt};
use object_store::path::Path as ObjectPath;
use object_store::{GetOptions, ObjectStore, ObjectStoreExt};

use crate::temp_file::TempFile;

#[derive(Debug, thiserror::Error)]
pub enum StoreError {
    #[error("no stored object {0}")]
    NotFound(String),
    #[error("object store: {0}")]
    Store(#[from] object_store::Error),
    #[error("{context}: {source}")]
    Io {
        context: String,
        #[source]
        source: std::io::Error,
    },
    #[error("the store URL {url:?} is not usable: {reason}")]
    Config { url: String, reason: String },
}

impl StoreError {
    fn from_store(key: &str, e: object_store::Error) -> StoreError {
        match e {
            object_store::Error::NotFound { .. } => StoreError::NotFound(key.to_string()),
            e => StoreError::Store(e),
        }
    }
}

/// One stored object, as listed.
#[derive(Debug, Clone)]
pub struct StoredObject {
    pub key: String,
    pub bytes: u64,
    pub modified_ms: i64,
}

pub type ByteStream = BoxStream<'static, Result<bytes::Bytes, StoreError>>;

/// The store of models and artifacts. Implementations provide `put_file`
/// (the only write) and the `object_store` they read through.
#[async_trait::async_trait]
pub trait BlobStore: Send + Sync + std::fmt::Debug {
    /// Moves a complete, fsynced temp file to `key`, atomically: readers see
    /// the whole object or none. An existing object at `key` is replaced.
    async fn put_file(&self, key: &str, file: TempFile) -> Result<(), StoreError>;

    fn objects(&self) -> &Arc<dyn ObjectStore>;

    /// The object as a plain file on this machine, where it is one.
    fn local_path(&self, _key: &str) -> Option<std::path::PathBuf> {
        None
    }

    /// Size of the object in bytes.
    async fn size(&self, key: &str) -> Result<u64, StoreError> {
        let meta = self
            .objects()
            .head(&ObjectPath::from(key))
            .await
            .map_err(|e| StoreError::from_store(key, e))?;
        Ok(meta.size)
    }

    /// Streams bytes `range` of the object (never the whole object in memory).
    async fn read(&self, key: &str, range: Range<u64>) -> Result<ByteStream, StoreError> {
        if range.is_empty() {
            return Ok(futures::stream::empty().boxed());
        }
        let opts = GetOptions::new().with_range(Some(range));
        let got = self
            .objects()
            .get_opts(&ObjectPath::from(key), opts)
            .await
            .map_err(|e| StoreError::from_store(key, e))?;
        Ok(got.into_stream().map_err(StoreError::Store).boxed())
    }

    /// Removes the object; one that is already gone is no error.
    async fn delete(&self, key: &str) -> Result<(), StoreError> {
        match self.objects().delete(&ObjectPath::from(key)).await {
            Ok(()) | Err(object_store::Error::NotFound { .. }) => Ok(()),
            Err(e) => Err(StoreError::Store(e)),
        }
    }

    /// Every object whose key starts with `prefix` + `/`.
    async fn list(&self, prefix: &str) -> Result<Vec<StoredObject>, StoreError> {
        let prefix = ObjectPath::from(prefix);
        let metas: Vec<_> = self.objects().list(Some(&prefix)).try_collect().await?;
        Ok(metas
            .into_iter()
            .map(|m| StoredObject {
                key: m.location.to_string(),
                bytes: m.size,
                modified_ms: m.last_modified.timestamp_millis(),
            })
            .collect())
    }

    /// Removes every object under `prefix` (e.g. `jobs/<id>`, a job's
    /// artifacts); the number removed.
    async fn delete_prefix(&self, prefix: &str) -> Result<u64, StoreError> {
        let mut n = 0;
        for o in self.list(prefix).await? {
            self.delete(&o.key).await?;
            n += 1;
        }
        Ok(n)
    }
}

/// The store named by `--object-store-url`: none = the local data folder.
pub fn open(
    url: Option<&str>,
    data_dir: &std::path::Path,
) -> Result<Arc<dyn BlobStore>, StoreError> {
    match url {
        None => Ok(Arc::new(local::LocalStore::open(data_dir)?)),
        Some(u) => Ok(Arc::new(s3::S3Store::from_env(u)?)),
    }
}
