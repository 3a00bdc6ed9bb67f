//! Objects as files under the data folder: a temp file (already fsynced) is
//! renamed into place and its folder fsynced, so a file that exists is
//! complete and survives a crash.

use std::path::{Path, PathBuf};
use std::sync::Arc;

use object_store::ObjectStore;
use object_store::local::LocalFileSystem;
use object_store::path::Path as ObjectPath;

use super::{BlobStore, StoreError};
use crate::temp_file::TempFile;

#[derive(Debug)]
pub struct LocalStore {
    root: PathBuf,
    fs: Arc<LocalFileSystem>,
    objects: Arc<dyn ObjectStore>,
}

impl LocalStore {
    pub fn open(root: &Path) -> Result<LocalStore, StoreError> {
        std::fs::create_dir_all(root).map_err(|source| StoreError::Io {
            context: format!("creating {}", root.display()),
            source,
        })?;
        // Empty folders go with their last object (a deleted job leaves none).
        let fs = Arc::new(LocalFileSystem::new_with_prefix(root)?.with_automatic_cleanup(true));
        Ok(LocalStore {
            root: root.to_path_buf(),
            objects: fs.clone(),
            fs,
        })
    }

    fn file_of(&self, key: &str) -> Result<PathBuf, StoreError> {
        Ok(self.fs.path_to_filesystem(&ObjectPath::from(key))?)
    }
}

#[async_trait::async_trait]
impl BlobStore for LocalStore {
    async fn put_file(&self, key: &str, file: TempFile) -> Result<(), StoreError> {
        let dest = self.file_of(key)?;
        let parent = dest.parent().unwrap_or(&self.root).to_path_buf();
        let io = |what: &str, p: &Path| {
            let context = format!("{what} {}", p.display());
            move |source| StoreError::Io { context, source }
        };
        tokio::fs::create_dir_all(&parent)
            .await
            .map_err(io("creating", &parent))?;
        tokio::fs::rename(file.path(), &dest)
            .await
            .map_err(io("renaming into", &dest))?;
        file.disown();
        sync_dir(&parent).await.map_err(io("syncing", &parent))
    }

    fn objects(&self) -> &Arc<dyn ObjectStore> {
        &self.objects
    }

    fn local_path(&self, key: &str) -> Option<PathBuf> {
        self.file_of(key).ok()
    }
}

async fn sync_dir(dir: &Path) -> std::io::Result<()> {
    let dir = dir.to_path_buf();
    tokio::task::spawn_blocking(move || std::fs::File::open(&dir)?.sync_all())
        .await
        .map_err(std::io::Error::other)?
}
