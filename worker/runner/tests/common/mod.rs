//! An in-process HTTP server speaking the worker side of the API (claim,
//! heartbeat, artifact upload, complete, fail, release, model download),
//! recording everything a worker sends so tests can check it. It serves the
//! contract of API.md; the real server's own tests cover its queue.

#![allow(dead_code)]

use std::collections::BTreeMap;
use std::net::SocketAddr;
use std::sync::{Arc, Mutex};
use std::time::Duration;

use aerosph_api::{
    ClaimRequest, ClaimResponse, CompleteRequest, ErrorBody, FailRequest, HeartbeatRequest,
    HeartbeatResponse, Job, JobState, Model, ReleaseRequest, Scenario, StlFormat, Units, codes,
};
use axum::Router;
use axum::body::Bytes;
use axum::extract::{Path, Query, State};
use axum::http::{HeaderMap, StatusCode};
use axum::response::{IntoResponse, Response};
use axum::routing::{get, post, put};
use sha2::{Digest, Sha256};
use time::OffsetDateTime;
use tokio::sync::Notify;
use uuid::Uuid;

pub const WORKER_TOKEN: &str = "worker-secret";
pub const LEASE: &str = "lease-1";

/// How the mock answers heartbeats.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub enum HeartbeatPlan {
    #[default]
    Accept,
    /// `cancel_requested: true` from the n-th heartbeat on (1-based).
    CancelAt(usize),
    /// 409 lease_lost from the n-th heartbeat on.
    LoseLeaseAt(usize),
}

#[derive(Default)]
pub struct Recorded {
    pub queue: Vec<ClaimResponse>,
    pub claims: Vec<ClaimRequest>,
    pub heartbeats: Vec<HeartbeatRequest>,
    pub artifacts: BTreeMap<String, Vec<u8>>,
    pub artifact_types: BTreeMap<String, String>,
    pub completed: Vec<CompleteRequest>,
    pub failed: Vec<FailRequest>,
    pub released: Vec<ReleaseRequest>,
    pub model_downloads: usize,
    pub plan: HeartbeatPlan,
    /// Serve these bytes instead of the model (to test digest checks).
    pub corrupt_model: bool,
}

pub struct Mock {
    pub addr: SocketAddr,
    pub state: Arc<Shared>,
}

pub struct Shared {
    pub rec: Mutex<Recorded>,
    pub models: Mutex<BTreeMap<Uuid, Vec<u8>>>,
    pub queued: Notify,
    /// Signalled on every accepted upload or report.
    pub activity: Notify,
}

impl Mock {
    pub async fn start() -> Mock {
        let state = Arc::new(Shared {
            rec: Mutex::new(Recorded::default()),
            models: Mutex::new(BTreeMap::new()),
            queued: Notify::new(),
            activity: Notify::new(),
        });
        let app = Router::new()
            .route("/v1/worker/claim", post(claim))
            .route("/v1/worker/jobs/{id}/heartbeat", post(heartbeat))
            .route("/v1/worker/jobs/{id}/artifacts/{*name}", put(upload))
            .route("/v1/worker/jobs/{id}/complete", post(complete))
            .route("/v1/worker/jobs/{id}/fail", post(fail))
            .route("/v1/worker/jobs/{id}/release", post(release))
            .route("/v1/worker/models/{id}/stl", get(model_stl))
            .with_state(state.clone());
        let listener = tokio::net::TcpListener::bind("127.0.0.1:0").await.unwrap();
        let addr = listener.local_addr().unwrap();
        tokio::spawn(async move { axum::serve(listener, app).await.unwrap() });
        Mock { addr, state }
    }

    pub fn url(&self) -> String {
        format!("http://{}", self.addr)
    }

    /// Stores an STL and queues a job for it.
    pub fn queue_job(&self, stl: Vec<u8>, scenario: serde_json::Value) -> Uuid {
        let model_id = Uuid::now_v7();
        let mut scenario = scenario;
        scenario["model_id"] = serde_json::json!(model_id);
        let scenario = Scenario::parse(scenario).expect("test scenario is valid");
        let sha = hex::encode(Sha256::digest(&stl));
        let now = OffsetDateTime::now_utc();
        let model = Model {
            id: model_id,
            name: "test".into(),
            units: Units::M,
            format: StlFormat::Binary,
            triangles: 12,
            degenerate_triangles: 0,
            bbox: aerosph_api::BBox {
                min: [0.0; 3],
                max: [1.0; 3],
            },
            sha256: sha,
            bytes: stl.len() as u64,
            watertight: true,
            open_edges: 0,
            volume_m3: None,
            created_at: now,
            warnings: Vec::new(),
        };
        let job_id = Uuid::now_v7();
        let job = Job {
            id: job_id,
            state: JobState::Running,
            scenario,
            model_id,
            created_at: now,
            started_at: Some(now),
            finished_at: None,
            attempts: 1,
            max_attempts: 3,
            releases: 0,
            worker_id: None,
            progress: None,
            error: None,
            cancel_requested: false,
            summary: None,
            estimate: None,
            outputs_expired_at: None,
            study_id: None,
        };
        self.state.models.lock().unwrap().insert(model_id, stl);
        self.state.rec.lock().unwrap().queue.push(ClaimResponse {
            job,
            model,
            model_url: format!("/v1/worker/models/{model_id}/stl"),
            lease_token: LEASE.into(),
            lease_expires_at: now + Duration::from_secs(60),
            lease_duration_s: 60.0,
            // Fast heartbeats keep the tests short.
            heartbeat_interval_s: 0.3,
            checkpoint_interval_s: 0.0,
            resume: None,
        });
        self.state.queued.notify_waiters();
        job_id
    }

    pub fn rec(&self) -> std::sync::MutexGuard<'_, Recorded> {
        self.state.rec.lock().unwrap()
    }

    pub async fn wait_for_claims(&self, n: usize) {
        self.wait_for("claims", |r| r.claims.len() >= n).await
    }

    /// Waits until `f` holds (checked on every recorded event), or panics.
    pub async fn wait_for(&self, what: &str, f: impl Fn(&Recorded) -> bool) {
        let deadline = tokio::time::Instant::now() + Duration::from_secs(120);
        loop {
            let notified = self.state.activity.notified();
            {
                let rec = self.rec();
                if f(&rec) {
                    return;
                }
                if let Some(failed) = rec.failed.first() {
                    panic!("waiting for {what}, the job failed: {}", failed.error);
                }
            }
            if tokio::time::timeout_at(deadline, notified).await.is_err() {
                panic!("timed out waiting for {what}");
            }
        }
    }
}

fn authorized(headers: &HeaderMap) -> bool {
    headers
        .get("authorization")
        .and_then(|v| v.to_str().ok())
        .is_some_and(|v| v == format!("Bearer {WORKER_TOKEN}"))
}

fn error(status: StatusCode, code: &str, msg: &str) -> Response {
    (status, axum::Json(ErrorBody::new(code, msg))).into_response()
}

fn lease_ok(token: &str) -> Result<(), Response> {
    if token == LEASE {
        Ok(())
    } else {
        Err(error(
            StatusCode::CONFLICT,
            codes::LEASE_LOST,
            "unknown lease",
        ))
    }
}

#[derive(serde::Deserialize)]
struct Wait {
    wait_s: Option<u64>,
}

async fn claim(
    State(s): State<Arc<Shared>>,
    headers: HeaderMap,
    Query(q): Query<Wait>,
    axum::Json(req): axum::Json<ClaimRequest>,
) -> Response {
    if !authorized(&headers) {
        return error(
            StatusCode::UNAUTHORIZED,
            codes::UNAUTHORIZED,
            "bad worker token",
        );
    }
    let deadline = tokio::time::Instant::now() + Duration::from_secs(q.wait_s.unwrap_or(30));
    loop {
        let notified = s.queued.notified();
        {
            let mut rec = s.rec.lock().unwrap();
            rec.claims.push(req.clone());
            let next = (!rec.queue.is_empty()).then(|| rec.queue.remove(0));
            drop(rec);
            s.activity.notify_waiters();
            if let Some(c) = next {
                return (StatusCode::OK, axum::Json(c)).into_response();
            }
        }
        if tokio::time::timeout_at(deadline, notified).await.is_err() {
            return StatusCode::NO_CONTENT.into_response();
        }
    }
}

async fn heartbeat(
    State(s): State<Arc<Shared>>,
    headers: HeaderMap,
    Path(_id): Path<Uuid>,
    axum::Json(req): axum::Json<HeartbeatRequest>,
) -> Response {
    if !authorized(&headers) {
        return error(
            StatusCode::UNAUTHORIZED,
            codes::UNAUTHORIZED,
            "bad worker token",
        );
    }
    if let Err(r) = lease_ok(&req.lease_token) {
        return r;
    }
    let n;
    let plan;
    {
        let mut rec = s.rec.lock().unwrap();
        rec.heartbeats.push(req);
        n = rec.heartbeats.len();
        plan = rec.plan;
    }
    s.activity.notify_waiters();
    match plan {
        HeartbeatPlan::LoseLeaseAt(k) if n >= k => {
            error(StatusCode::CONFLICT, codes::LEASE_LOST, "lease expired")
        }
        _ => {
            let cancel = matches!(plan, HeartbeatPlan::CancelAt(k) if n >= k);
            axum::Json(HeartbeatResponse {
                lease_expires_at: OffsetDateTime::now_utc() + Duration::from_secs(60),
                cancel_requested: cancel,
            })
            .into_response()
        }
    }
}

async fn upload(
    State(s): State<Arc<Shared>>,
    headers: HeaderMap,
    Path((_id, name)): Path<(Uuid, String)>,
    body: Bytes,
) -> Response {
    if !authorized(&headers) {
        return error(
            StatusCode::UNAUTHORIZED,
            codes::UNAUTHORIZED,
            "bad worker token",
        );
    }
    let lease = headers
        .get(aerosph_api::LEASE_TOKEN_HEADER)
        .and_then(|v| v.to_str().ok())
        .unwrap_or("");
    if let Err(r) = lease_ok(lease) {
        return r;
    }
    if aerosph_api::validate_artifact_name(&name).is_err() {
        return error(
            StatusCode::BAD_REQUEST,
            codes::INVALID_ARTIFACT_NAME,
            "bad name",
        );
    }
    let ct = headers
        .get("content-type")
        .and_then(|v| v.to_str().ok())
        .unwrap_or("")
        .to_string();
    {
        let mut rec = s.rec.lock().unwrap();
        rec.artifacts.insert(name.clone(), body.to_vec());
        rec.artifact_types.insert(name, ct);
    }
    s.activity.notify_waiters();
    StatusCode::CREATED.into_response()
}

async fn complete(
    State(s): State<Arc<Shared>>,
    axum::Json(req): axum::Json<CompleteRequest>,
) -> Response {
    if let Err(r) = lease_ok(&req.lease_token) {
        return r;
    }
    s.rec.lock().unwrap().completed.push(req);
    s.activity.notify_waiters();
    StatusCode::OK.into_response()
}

async fn fail(State(s): State<Arc<Shared>>, axum::Json(req): axum::Json<FailRequest>) -> Response {
    if let Err(r) = lease_ok(&req.lease_token) {
        return r;
    }
    s.rec.lock().unwrap().failed.push(req);
    s.activity.notify_waiters();
    StatusCode::OK.into_response()
}

async fn release(
    State(s): State<Arc<Shared>>,
    axum::Json(req): axum::Json<ReleaseRequest>,
) -> Response {
    if let Err(r) = lease_ok(&req.lease_token) {
        return r;
    }
    s.rec.lock().unwrap().released.push(req);
    s.activity.notify_waiters();
    StatusCode::OK.into_response()
}

async fn model_stl(
    State(s): State<Arc<Shared>>,
    headers: HeaderMap,
    Path(id): Path<Uuid>,
) -> Response {
    if !authorized(&headers) {
        return error(
            StatusCode::UNAUTHORIZED,
            codes::UNAUTHORIZED,
            "bad worker token",
        );
    }
    let Some(mut bytes) = s.models.lock().unwrap().get(&id).cloned() else {
        return error(StatusCode::NOT_FOUND, codes::NOT_FOUND, "no such model");
    };
    {
        let mut rec = s.rec.lock().unwrap();
        rec.model_downloads += 1;
        if rec.corrupt_model && !bytes.is_empty() {
            bytes[0] ^= 0xff;
        }
    }
    (StatusCode::OK, bytes).into_response()
}

/// A binary STL of a cube of edge `edge_m` standing on z = 0.
pub fn cube_stl(edge_m: f64) -> Vec<u8> {
    let mut out = Vec::new();
    aerosph_geometry::stl::write_binary(&mut out, &aerosph_geometry::samples::cube(edge_m))
        .unwrap();
    out
}

/// A scenario small enough to run in a second or two on two cores: a 1 m
/// cube in a short tunnel at 0.25 m spacing.
pub fn small_scenario(duration_s: f64, snapshot_interval_s: f64) -> serde_json::Value {
    serde_json::json!({
        "model_id": Uuid::nil(),
        "wind": {"speed_m_s": 5.0, "direction_deg": 270.0, "reference_height_m": 1.0,
                 "profile": {"kind": "uniform"}},
        "resolution": {"particle_spacing_m": 0.25},
        "domain": {"upstream_m": 2.5, "downstream_m": 3.0, "lateral_m": 1.5, "height_m": 2.5},
        "duration_s": duration_s,
        "outputs": {"snapshot_interval_s": snapshot_interval_s,
                    "slice_heights_m": [0.5], "vertical_slices": [{"axis": "y", "offset_m": 0.0}],
                    "point_cloud_stride": 2,
                    "probes": [{"name": "front", "position_m": [-1.0, 0.0, 0.5]}]},
        "backend": "cpu"
    })
}
