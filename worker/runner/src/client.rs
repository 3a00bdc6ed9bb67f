//! HTTP client of the worker protocol (`/v1/worker/*`, API.md "Workers").
//!
//! reqwest with rustls; artifact uploads stream from disk and model
//! downloads stream to disk, so neither is ever held whole in memory.

use std::path::Path;
use std::time::Duration;

use aerosph_api::{
    CHECKPOINT_ARTIFACT, CHECKPOINT_SIM_TIME_HEADER, CHECKPOINT_STEP_HEADER, ClaimRequest,
    ClaimResponse, CompleteRequest, ErrorBody, FailRequest, HeartbeatRequest, HeartbeatResponse,
    LEASE_TOKEN_HEADER, MeasuredRate, Progress, ReleaseRequest, codes,
};
use futures::StreamExt;
use reqwest::{Method, RequestBuilder, Response, StatusCode};
use sha2::{Digest, Sha256};
use tokio::io::{AsyncReadExt, AsyncSeekExt, AsyncWriteExt};
use uuid::Uuid;

/// What went wrong talking to the server.
#[derive(Debug, thiserror::Error)]
pub enum ClientError {
    /// Connection refused, reset, timed out… worth retrying.
    #[error("{what}: {source}")]
    Network {
        what: String,
        #[source]
        source: reqwest::Error,
    },
    /// The server took the job away (lease expired, job cancelled or reclaimed).
    #[error("{what}: the server says the lease is lost: {message}")]
    LeaseLost { what: String, message: String },
    /// Any other non-success answer.
    #[error("{what}: HTTP {status} {code}: {message}")]
    Status {
        what: String,
        status: StatusCode,
        code: String,
        message: String,
    },
    #[error("{what}: unexpected answer: {detail}")]
    Protocol { what: String, detail: String },
    #[error("{what}: {source}")]
    Io {
        what: String,
        #[source]
        source: std::io::Error,
    },
    #[error("bad server URL {url:?}: {detail}")]
    BadUrl { url: String, detail: String },
}

impl ClientError {
    /// Transient failures: the network, or the server being briefly unable
    /// (5xx, 429, 408); the same call may succeed later.
    pub fn is_transient(&self) -> bool {
        match self {
            ClientError::Network { .. } => true,
            ClientError::Status { status, .. } => {
                status.is_server_error()
                    || *status == StatusCode::TOO_MANY_REQUESTS
                    || *status == StatusCode::REQUEST_TIMEOUT
            }
            _ => false,
        }
    }

    pub fn is_lease_lost(&self) -> bool {
        matches!(self, ClientError::LeaseLost { .. })
    }
}

/// A client of one server, with the worker token.
#[derive(Debug, Clone)]
pub struct ServerClient {
    http: reqwest::Client,
    base: String,
    token: Option<String>,
}

/// How long a claim may wait on the server (API: wait_s ≤ 60).
pub const CLAIM_WAIT_S: u32 = 30;

impl ServerClient {
    pub fn new(server_url: &str, token: Option<String>) -> Result<Self, ClientError> {
        let base = server_url.trim_end_matches('/').to_string();
        let parsed = reqwest::Url::parse(&base).map_err(|e| ClientError::BadUrl {
            url: server_url.to_string(),
            detail: e.to_string(),
        })?;
        if !matches!(parsed.scheme(), "http" | "https") {
            return Err(ClientError::BadUrl {
                url: server_url.to_string(),
                detail: "the scheme must be http or https".into(),
            });
        }
        let http = reqwest::Client::builder()
            .connect_timeout(Duration::from_secs(10))
            // Reads time out per chunk, not per body, so long transfers live.
            .read_timeout(Duration::from_secs(120))
            .user_agent(concat!("aerosph-worker/", env!("CARGO_PKG_VERSION")))
            .build()
            .map_err(|e| ClientError::Network {
                what: "building the HTTP client".into(),
                source: e,
            })?;
        Ok(Self {
            http,
            base,
            token: token.filter(|t| !t.is_empty()),
        })
    }

    pub fn base_url(&self) -> &str {
        &self.base
    }

    fn request(&self, method: Method, path: &str) -> RequestBuilder {
        let rb = self.http.request(method, format!("{}{path}", self.base));
        match &self.token {
            Some(t) => rb.bearer_auth(t),
            None => rb,
        }
    }

    /// Long-polls for a job: `None` when nothing was queued during the wait.
    pub async fn claim(
        &self,
        req: &ClaimRequest,
        wait_s: u32,
    ) -> Result<Option<ClaimResponse>, ClientError> {
        let what = "claiming a job";
        let resp = self
            .request(Method::POST, &format!("/v1/worker/claim?wait_s={wait_s}"))
            .timeout(Duration::from_secs(u64::from(wait_s) + 30))
            .json(req)
            .send()
            .await
            .map_err(|e| network(what, e))?;
        if resp.status() == StatusCode::NO_CONTENT {
            return Ok(None);
        }
        let resp = check(what, resp).await?;
        Ok(Some(json(what, resp).await?))
    }

    pub async fn heartbeat(
        &self,
        job_id: Uuid,
        lease_token: &str,
        progress: Option<Progress>,
        log: Vec<String>,
        rate: Option<MeasuredRate>,
    ) -> Result<HeartbeatResponse, ClientError> {
        let what = "sending a heartbeat";
        let body = HeartbeatRequest {
            lease_token: lease_token.to_string(),
            progress,
            log,
            rate,
        };
        let resp = self
            .request(Method::POST, &format!("/v1/worker/jobs/{job_id}/heartbeat"))
            .timeout(Duration::from_secs(30))
            .json(&body)
            .send()
            .await
            .map_err(|e| network(what, e))?;
        json(what, check(what, resp).await?).await
    }

    /// Streams the file at `path` as artifact `name` of the job. A
    /// checkpoint declares its sim time and step, read from the header of
    /// the very file it sends.
    pub async fn upload_artifact(
        &self,
        job_id: Uuid,
        lease_token: &str,
        name: &str,
        path: &Path,
    ) -> Result<(), ClientError> {
        let what = format!("uploading artifact {name}");
        let mut file = tokio::fs::File::open(path)
            .await
            .map_err(|e| io(&what, e))?;
        let len = file.metadata().await.map_err(|e| io(&what, e))?.len();
        let mut rb = self.request(
            Method::PUT,
            &format!("/v1/worker/jobs/{job_id}/artifacts/{name}"),
        );
        if name == CHECKPOINT_ARTIFACT {
            let h = checkpoint_header(&mut file, &what).await?;
            rb = rb
                .header(CHECKPOINT_SIM_TIME_HEADER, h.sim_time_s.to_string())
                .header(CHECKPOINT_STEP_HEADER, h.step.to_string());
        }
        let stream = tokio_util::io::ReaderStream::with_capacity(file, 256 * 1024);
        let resp = rb
            .header(LEASE_TOKEN_HEADER, lease_token)
            .header(
                reqwest::header::CONTENT_TYPE,
                aerosph_api::content_type_for(name),
            )
            .header(reqwest::header::CONTENT_LENGTH, len)
            .body(reqwest::Body::wrap_stream(stream))
            .send()
            .await
            .map_err(|e| network(&what, e))?;
        check(&what, resp).await?;
        Ok(())
    }

    /// Streams artifact `name` of a job this worker holds into `dest` (a
    /// resumed job's checkpoint and segments).
    pub async fn download_artifact(
        &self,
        job_id: Uuid,
        lease_token: &str,
        name: &str,
        dest: &Path,
    ) -> Result<(), ClientError> {
        let what = format!("downloading artifact {name}");
        let resp = self
            .request(
                Method::GET,
                &format!("/v1/worker/jobs/{job_id}/artifacts/{name}"),
            )
            .header(LEASE_TOKEN_HEADER, lease_token)
            .send()
            .await
            .map_err(|e| network(&what, e))?;
        let resp = check(&what, resp).await?;
        if let Some(dir) = dest.parent() {
            tokio::fs::create_dir_all(dir)
                .await
                .map_err(|e| io(&what, e))?;
        }
        let mut file = tokio::fs::File::create(dest)
            .await
            .map_err(|e| io(&what, e))?;
        let mut body = resp.bytes_stream();
        while let Some(chunk) = body.next().await {
            let chunk = chunk.map_err(|e| network(&what, e))?;
            file.write_all(&chunk).await.map_err(|e| io(&what, e))?;
        }
        file.flush().await.map_err(|e| io(&what, e))?;
        Ok(())
    }

    /// Streams the model at `model_url` (relative to the server) into
    /// `dest`, returning the SHA-256 (hex) of what arrived.
    pub async fn download(&self, model_url: &str, dest: &Path) -> Result<String, ClientError> {
        let what = format!("downloading {model_url}");
        if !model_url.starts_with('/') {
            return Err(ClientError::Protocol {
                what,
                detail: format!("model_url {model_url:?} is not a path on the server"),
            });
        }
        let resp = self
            .request(Method::GET, model_url)
            .send()
            .await
            .map_err(|e| network(&what, e))?;
        let resp = check(&what, resp).await?;
        let mut file = tokio::fs::File::create(dest)
            .await
            .map_err(|e| io(&what, e))?;
        let mut hasher = Sha256::new();
        let mut body = resp.bytes_stream();
        while let Some(chunk) = body.next().await {
            let chunk = chunk.map_err(|e| network(&what, e))?;
            hasher.update(&chunk);
            file.write_all(&chunk).await.map_err(|e| io(&what, e))?;
        }
        file.sync_all().await.map_err(|e| io(&what, e))?;
        Ok(hex::encode(hasher.finalize()))
    }

    pub async fn complete(
        &self,
        job_id: Uuid,
        lease_token: &str,
        summary: serde_json::Value,
        rate: Option<MeasuredRate>,
    ) -> Result<(), ClientError> {
        let body = CompleteRequest {
            lease_token: lease_token.to_string(),
            summary,
            rate,
        };
        self.post_json(
            "completing the job",
            &format!("/v1/worker/jobs/{job_id}/complete"),
            &body,
        )
        .await
    }

    pub async fn fail(
        &self,
        job_id: Uuid,
        lease_token: &str,
        error: &str,
        retryable: bool,
    ) -> Result<(), ClientError> {
        let body = FailRequest {
            lease_token: lease_token.to_string(),
            error: error.to_string(),
            retryable,
        };
        self.post_json(
            "failing the job",
            &format!("/v1/worker/jobs/{job_id}/fail"),
            &body,
        )
        .await
    }

    /// Hands the job back to the queue (clean shutdown); the attempt is not counted.
    pub async fn release(
        &self,
        job_id: Uuid,
        lease_token: &str,
        reason: &str,
    ) -> Result<(), ClientError> {
        let body = ReleaseRequest {
            lease_token: lease_token.to_string(),
            reason: Some(reason.to_string()),
        };
        self.post_json(
            "releasing the job",
            &format!("/v1/worker/jobs/{job_id}/release"),
            &body,
        )
        .await
    }

    async fn post_json<T: serde::Serialize>(
        &self,
        what: &str,
        path: &str,
        body: &T,
    ) -> Result<(), ClientError> {
        let resp = self
            .request(Method::POST, path)
            .timeout(Duration::from_secs(60))
            .json(body)
            .send()
            .await
            .map_err(|e| network(what, e))?;
        check(what, resp).await?;
        Ok(())
    }
}

/// The header of the checkpoint `file`, which is left at its start.
async fn checkpoint_header(
    file: &mut tokio::fs::File,
    what: &str,
) -> Result<crate::checkpoint::Header, ClientError> {
    let mut head = Vec::new();
    (&mut *file)
        .take(64 * 1024)
        .read_to_end(&mut head)
        .await
        .map_err(|e| io(what, e))?;
    file.rewind().await.map_err(|e| io(what, e))?;
    crate::checkpoint::format::read_header(head.as_slice()).map_err(|e| ClientError::Protocol {
        what: what.to_string(),
        detail: e.to_string(),
    })
}

fn network(what: &str, source: reqwest::Error) -> ClientError {
    ClientError::Network {
        what: what.to_string(),
        source,
    }
}

fn io(what: &str, source: std::io::Error) -> ClientError {
    ClientError::Io {
        what: what.to_string(),
        source,
    }
}

/// Success passes through; an error answer becomes a [`ClientError`] with
/// the server's `{"error":{code,message}}` when it sent one.
async fn check(what: &str, resp: Response) -> Result<Response, ClientError> {
    let status = resp.status();
    if status.is_success() {
        return Ok(resp);
    }
    let text = resp.text().await.unwrap_or_default();
    let (code, message) = match serde_json::from_str::<ErrorBody>(&text) {
        Ok(b) => (b.error.code, b.error.message),
        Err(_) => (String::new(), text.chars().take(500).collect()),
    };
    if status == StatusCode::CONFLICT && code == codes::LEASE_LOST {
        return Err(ClientError::LeaseLost {
            what: what.to_string(),
            message,
        });
    }
    Err(ClientError::Status {
        what: what.to_string(),
        status,
        code,
        message,
    })
}

async fn json<T: serde::de::DeserializeOwned>(
    what: &str,
    resp: Response,
) -> Result<T, ClientError> {
    let bytes = resp.bytes().await.map_err(|e| network(what, e))?;
    serde_json::from_slice(&bytes).map_err(|e| ClientError::Protocol {
        what: what.to_string(),
        detail: e.to_string(),
    })
}
