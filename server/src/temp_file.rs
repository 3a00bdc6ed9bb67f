//! Uploads received into `<data-dir>/tmp`: streamed to disk, hashed on the
//! way, fsynced. A [`TempFile`] removes its file when dropped unless a store
//! took it, so a request dropped anywhere (client gone mid-validation, a
//! timeout) leaves nothing behind.

use std::path::{Path, PathBuf};

use futures::{Stream, StreamExt};
use sha2::{Digest, Sha256};
use tokio::io::AsyncWriteExt;
use uuid::Uuid;

/// A completely received upload, not yet in its final place.
#[derive(Debug)]
pub struct TempFile {
    path: PathBuf,
    pub bytes: u64,
    pub sha256: String,
    /// Cleared once the file was moved away (it is no longer ours to remove).
    owned: bool,
}

impl TempFile {
    pub fn path(&self) -> &Path {
        &self.path
    }

    /// The file was renamed into a store: it must survive this guard.
    pub fn disown(mut self) {
        self.owned = false;
    }
}

impl Drop for TempFile {
    fn drop(&mut self) {
        // Synchronous on purpose: unlinking is cheap and Drop cannot await.
        if self.owned {
            let _ = std::fs::remove_file(&self.path);
        }
    }
}

#[derive(Debug, thiserror::Error)]
pub enum UploadError {
    #[error("the body is larger than the limit of {limit} bytes")]
    TooLarge { limit: u64 },
    #[error("reading the request body failed: {0}")]
    Body(String),
    #[error("the request body stalled for longer than the body idle timeout")]
    Stalled,
    #[error("writing {path}: {source}")]
    Io {
        path: PathBuf,
        #[source]
        source: std::io::Error,
    },
}

/// A body stream's error: the idle timeout's (tower-http) anywhere in its
/// chain is a stall, anything else a broken body.
fn body_error(e: &(dyn std::error::Error + 'static)) -> UploadError {
    let mut src = Some(e);
    while let Some(s) = src {
        if s.is::<tower_http::timeout::TimeoutError>() {
            return UploadError::Stalled;
        }
        src = s.source();
    }
    UploadError::Body(e.to_string())
}

pub(crate) fn io_err(path: &Path) -> impl FnOnce(std::io::Error) -> UploadError + '_ {
    move |source| UploadError::Io {
        path: path.to_path_buf(),
        source,
    }
}

/// The folder of temp files; emptied at start (an upload that never reached
/// its store was never accepted).
#[derive(Debug, Clone)]
pub struct TempDir {
    dir: PathBuf,
}

impl TempDir {
    pub async fn open(dir: PathBuf) -> std::io::Result<TempDir> {
        tokio::fs::create_dir_all(&dir).await?;
        let mut rd = tokio::fs::read_dir(&dir).await?;
        while let Some(e) = rd.next_entry().await? {
            let _ = tokio::fs::remove_file(e.path()).await;
        }
        Ok(TempDir { dir })
    }

    pub fn path(&self) -> &Path {
        &self.dir
    }

    /// A new empty temp file, removed again when the guard drops.
    pub async fn create(&self) -> Result<(TempFile, tokio::fs::File), UploadError> {
        let path = self.dir.join(format!("{}.part", Uuid::now_v7()));
        let file = tokio::fs::File::create(&path)
            .await
            .map_err(io_err(&path))?;
        let guard = TempFile {
            path,
            bytes: 0,
            sha256: String::new(),
            owned: true,
        };
        Ok((guard, file))
    }

    /// Streams `body` into a new temp file, hashing on the way; at most `limit` bytes.
    pub async fn receive<S, E>(&self, body: S, limit: u64) -> Result<TempFile, UploadError>
    where
        S: Stream<Item = Result<bytes::Bytes, E>>,
        E: std::error::Error + 'static,
    {
        let mut body = std::pin::pin!(body);
        let (mut tmp, file) = self.create().await?;
        let mut out = tokio::io::BufWriter::with_capacity(1 << 20, file);
        let mut hasher = Sha256::new();
        while let Some(chunk) = body.next().await {
            let chunk = chunk.map_err(|e| body_error(&e))?;
            tmp.bytes += chunk.len() as u64;
            if tmp.bytes > limit {
                return Err(UploadError::TooLarge { limit });
            }
            hasher.update(&chunk);
            out.write_all(&chunk).await.map_err(io_err(&tmp.path))?;
        }
        out.flush().await.map_err(io_err(&tmp.path))?;
        out.get_ref().sync_all().await.map_err(io_err(&tmp.path))?;
        tmp.sha256 = hex::encode(hasher.finalize());
        Ok(tmp)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[tokio::test]
    async fn a_dropped_guard_removes_its_file_and_a_disowned_one_keeps_it() {
        let dir = tempfile::tempdir().unwrap();
        let tmp_dir = TempDir::open(dir.path().join("tmp")).await.unwrap();
        let body =
            futures::stream::iter([Ok::<_, std::io::Error>(bytes::Bytes::from_static(b"abc"))]);
        let t = tmp_dir.receive(body, 10).await.unwrap();
        let path = t.path().to_path_buf();
        assert_eq!(std::fs::read(&path).unwrap(), b"abc");
        drop(t);
        assert!(!path.exists());

        let (t, _) = tmp_dir.create().await.unwrap();
        let path = t.path().to_path_buf();
        t.disown();
        assert!(path.exists());
    }

    #[tokio::test]
    async fn an_oversized_body_leaves_no_file() {
        let dir = tempfile::tempdir().unwrap();
        let tmp_dir = TempDir::open(dir.path().join("tmp")).await.unwrap();
        let body = futures::stream::iter([Ok::<_, std::io::Error>(bytes::Bytes::from_static(
            b"abcdef",
        ))]);
        let err = tmp_dir.receive(body, 3).await.unwrap_err();
        assert!(matches!(err, UploadError::TooLarge { limit: 3 }));
        assert_eq!(std::fs::read_dir(tmp_dir.path()).unwrap().count(), 0);
    }
}
