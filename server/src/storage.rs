//! Files under the data directory: models by SHA-256, artifacts per job.
//! Every write goes to a temp file in `tmp/`, is fsynced, renamed into place
//! and its folder fsynced, so a file that exists is complete.

use std::path::{Path, PathBuf};

use futures::{Stream, StreamExt};
use sha2::{Digest, Sha256};
use tokio::io::AsyncWriteExt;
use uuid::Uuid;

#[derive(Debug, Clone)]
pub struct Storage {
    root: PathBuf,
}

/// A completely received upload, not yet in its final place.
#[derive(Debug)]
pub struct TempFile {
    pub path: PathBuf,
    pub bytes: u64,
    pub sha256: String,
}

#[derive(Debug, thiserror::Error)]
pub enum UploadError {
    #[error("the body is larger than the limit of {limit} bytes")]
    TooLarge { limit: u64 },
    #[error("reading the request body failed: {0}")]
    Body(String),
    #[error("writing {path}: {source}")]
    Io {
        path: PathBuf,
        #[source]
        source: std::io::Error,
    },
}

fn io_err(path: &Path) -> impl FnOnce(std::io::Error) -> UploadError + '_ {
    move |source| UploadError::Io {
        path: path.to_path_buf(),
        source,
    }
}

impl Storage {
    /// Creates the folders and clears temp files a previous run left behind
    /// (an upload that never reached its rename was never accepted).
    pub async fn open(root: &Path) -> anyhow::Result<Storage> {
        let s = Storage {
            root: root.to_path_buf(),
        };
        for d in [s.models_dir(), s.jobs_dir(), s.tmp_dir()] {
            tokio::fs::create_dir_all(&d).await?;
        }
        let mut rd = tokio::fs::read_dir(s.tmp_dir()).await?;
        while let Some(e) = rd.next_entry().await? {
            let _ = tokio::fs::remove_file(e.path()).await;
        }
        Ok(s)
    }

    pub fn root(&self) -> &Path {
        &self.root
    }
    pub fn models_dir(&self) -> PathBuf {
        self.root.join("models")
    }
    pub fn jobs_dir(&self) -> PathBuf {
        self.root.join("jobs")
    }
    fn tmp_dir(&self) -> PathBuf {
        self.root.join("tmp")
    }

    /// Content-addressed place of a model file.
    pub fn model_path(&self, sha256: &str) -> PathBuf {
        self.models_dir().join(format!("{sha256}.stl"))
    }

    /// Place of an artifact; `name` must have passed `validate_artifact_name`.
    pub fn artifact_path(&self, job: Uuid, name: &str) -> PathBuf {
        let mut p = self.jobs_dir().join(job.to_string());
        for seg in name.split('/') {
            p.push(seg);
        }
        p
    }

    /// Streams `body` into a new temp file, hashing on the way; at most `limit` bytes.
    pub async fn receive<S, E>(&self, body: S, limit: u64) -> Result<TempFile, UploadError>
    where
        S: Stream<Item = Result<bytes::Bytes, E>>,
        E: std::fmt::Display,
    {
        let mut body = std::pin::pin!(body);
        let path = self.tmp_dir().join(format!("{}.part", Uuid::now_v7()));
        let file = tokio::fs::File::create(&path)
            .await
            .map_err(io_err(&path))?;
        let mut out = tokio::io::BufWriter::with_capacity(1 << 20, file);
        let mut hasher = Sha256::new();
        let mut bytes = 0u64;
        let result: Result<(), UploadError> = async {
            while let Some(chunk) = body.next().await {
                let chunk = chunk.map_err(|e| UploadError::Body(e.to_string()))?;
                bytes += chunk.len() as u64;
                if bytes > limit {
                    return Err(UploadError::TooLarge { limit });
                }
                hasher.update(&chunk);
                out.write_all(&chunk).await.map_err(io_err(&path))?;
            }
            out.flush().await.map_err(io_err(&path))?;
            out.get_ref().sync_all().await.map_err(io_err(&path))?;
            Ok(())
        }
        .await;
        if let Err(e) = result {
            drop(out);
            let _ = tokio::fs::remove_file(&path).await;
            return Err(e);
        }
        Ok(TempFile {
            path,
            bytes,
            sha256: hex::encode(hasher.finalize()),
        })
    }

    /// Drops a temp file that will not be kept.
    pub async fn discard(&self, tmp: TempFile) {
        let _ = tokio::fs::remove_file(&tmp.path).await;
    }

    /// Moves a (synced) temp file to `dest` atomically and syncs the folder.
    pub async fn commit(&self, tmp: &TempFile, dest: &Path) -> Result<(), UploadError> {
        let parent = dest.parent().unwrap_or(&self.root).to_path_buf();
        tokio::fs::create_dir_all(&parent)
            .await
            .map_err(io_err(&parent))?;
        tokio::fs::rename(&tmp.path, dest)
            .await
            .map_err(io_err(dest))?;
        sync_dir(&parent).await.map_err(io_err(&parent))
    }
}

async fn sync_dir(dir: &Path) -> std::io::Result<()> {
    let dir = dir.to_path_buf();
    tokio::task::spawn_blocking(move || std::fs::File::open(&dir)?.sync_all())
        .await
        .map_err(std::io::Error::other)?
}
