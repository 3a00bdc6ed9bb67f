//! Objects in an S3-compatible bucket (`s3://bucket/prefix`), configured by
//! the standard `AWS_*` environment variables (`AWS_ENDPOINT`,
//! `AWS_ACCESS_KEY_ID`, `AWS_SECRET_ACCESS_KEY`, `AWS_REGION`,
//! `AWS_ALLOW_HTTP`). A temp file goes up as a multipart upload, part by
//! part from disk; S3 makes the object visible only when it completes.

use std::sync::Arc;

use object_store::ObjectStore;
use object_store::aws::AmazonS3Builder;
use object_store::buffered::BufWriter;
use object_store::path::Path as ObjectPath;
use object_store::prefix::PrefixStore;
use tokio::io::AsyncWriteExt;

use super::{BlobStore, StoreError};
use crate::temp_file::TempFile;

/// Size of one uploaded part; at most `PARTS_IN_FLIGHT` are held at once.
const PART_BYTES: usize = 8 << 20;
const PARTS_IN_FLIGHT: usize = 2;

#[derive(Debug)]
pub struct S3Store {
    objects: Arc<dyn ObjectStore>,
}

impl S3Store {
    pub fn from_env(url: &str) -> Result<S3Store, StoreError> {
        let config = |reason: &str| StoreError::Config {
            url: url.to_string(),
            reason: reason.to_string(),
        };
        let rest = url
            .strip_prefix("s3://")
            .ok_or_else(|| config("only s3://bucket[/prefix] URLs are supported"))?;
        let (bucket, prefix) = rest.split_once('/').unwrap_or((rest, ""));
        if bucket.is_empty() {
            return Err(config("the URL names no bucket"));
        }
        let s3 = AmazonS3Builder::from_env()
            .with_bucket_name(bucket)
            .build()?;
        let prefix = prefix.trim_matches('/');
        let objects: Arc<dyn ObjectStore> = if prefix.is_empty() {
            Arc::new(s3)
        } else {
            Arc::new(PrefixStore::new(s3, prefix))
        };
        Ok(S3Store { objects })
    }
}

#[async_trait::async_trait]
impl BlobStore for S3Store {
    async fn put_file(&self, key: &str, file: TempFile) -> Result<(), StoreError> {
        let io = |what: &str| {
            let context = format!("{what} {key}");
            move |source| StoreError::Io { context, source }
        };
        let mut src = tokio::fs::File::open(file.path())
            .await
            .map_err(io("opening the upload of"))?;
        let mut dst =
            BufWriter::with_capacity(self.objects.clone(), ObjectPath::from(key), PART_BYTES)
                .with_max_concurrency(PARTS_IN_FLIGHT);
        let copied = tokio::io::copy(&mut src, &mut dst).await;
        if let Err(e) = copied {
            let _ = dst.abort().await;
            return Err(io("uploading")(e));
        }
        dst.shutdown()
            .await
            .map_err(io("completing the upload of"))?;
        // `file` drops here: the local temp copy goes.
        Ok(())
    }

    fn objects(&self) -> &Arc<dyn ObjectStore> {
        &self.objects
    }
}
