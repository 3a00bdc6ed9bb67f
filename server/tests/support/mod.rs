//! What the server's test binaries share: a server on a free port (on
//! SQLite, or on its own Postgres database when `AEROSPH_TEST_DATABASE_URL`
//! is set: `db`), STL bytes written here, and the worker's side of a job
//! (claim, artifact upload).

#![allow(dead_code)] // each test binary uses a part

pub mod db;

use aerosph_server::{Config, Server};
use reqwest::{Client, StatusCode};
use serde_json::{Value, json};

pub const WORKER_TOKEN: &str = "test-worker-token-0123456789";

pub async fn start(dir: &std::path::Path, tweak: impl FnOnce(&mut Config)) -> Server {
    let mut cfg = Config::local(dir);
    cfg.listen = "127.0.0.1:0".parse().unwrap();
    cfg.workers = 0;
    cfg.worker_token = Some(WORKER_TOKEN.into());
    cfg.database_url = db::database_url_for(dir).await;
    tweak(&mut cfg);
    aerosph_server::start(cfg).await.expect("server starts")
}

/// A binary STL written here, independently of the geometry crate's writer.
pub fn binary_stl(tris: &[[[f32; 3]; 3]]) -> Vec<u8> {
    let mut b = vec![0u8; 80];
    b.extend_from_slice(&(tris.len() as u32).to_le_bytes());
    for t in tris {
        b.extend_from_slice(&[0u8; 12]);
        for v in t {
            for c in v {
                b.extend_from_slice(&c.to_le_bytes());
            }
        }
        b.extend_from_slice(&[0u8; 2]);
    }
    b
}

/// The 12 triangles of the cube [0, e]³, outward normals.
pub fn cube(e: f32) -> Vec<[[f32; 3]; 3]> {
    let p = |i: usize| {
        [
            if i & 1 != 0 { e } else { 0.0 },
            if i & 2 != 0 { e } else { 0.0 },
            if i & 4 != 0 { e } else { 0.0 },
        ]
    };
    let quads = [
        [0, 2, 3, 1],
        [4, 5, 7, 6],
        [0, 1, 5, 4],
        [2, 6, 7, 3],
        [0, 4, 6, 2],
        [1, 3, 7, 5],
    ];
    quads
        .iter()
        .flat_map(|q| [[p(q[0]), p(q[1]), p(q[2])], [p(q[0]), p(q[2]), p(q[3])]])
        .collect()
}

/// A binary STL of the cube [0, 10]³ (12 triangles, 684 bytes).
pub fn cube_stl() -> Vec<u8> {
    binary_stl(&cube(10.0))
}

/// Uploads the cube of edge `e`: the model.
pub async fn upload_cube(c: &Client, url: &str, e: f32) -> Value {
    let r = c
        .post(format!("{url}/v1/models?name=cube"))
        .header("content-type", "application/octet-stream")
        .body(binary_stl(&cube(e)))
        .send()
        .await
        .unwrap();
    assert_eq!(r.status(), StatusCode::CREATED);
    r.json().await.unwrap()
}

/// A cube model, a job on it, claimed: (model, job id, lease token).
pub async fn running_job(c: &Client, url: &str) -> (Value, String, String) {
    let model = upload_cube(c, url, 10.0).await;
    let r = c
        .post(format!("{url}/v1/jobs"))
        .json(
            &json!({"model_id": model["id"], "wind": {"speed_m_s": 10.0, "direction_deg": 270.0},
            "duration_s": 1.0}),
        )
        .send()
        .await
        .unwrap();
    assert_eq!(r.status(), StatusCode::CREATED);
    let job: Value = r.json().await.unwrap();
    let r = c
        .post(format!("{url}/v1/worker/claim?wait_s=0"))
        .bearer_auth(WORKER_TOKEN)
        .json(&json!({"worker_id": "test/w", "backends": ["cpu"]}))
        .send()
        .await
        .unwrap();
    assert_eq!(r.status(), StatusCode::OK);
    let claim: Value = r.json().await.unwrap();
    let token = claim["lease_token"].as_str().unwrap().to_string();
    (model, job["id"].as_str().unwrap().to_string(), token)
}

/// Claims a job as `worker` without waiting: the status and the claim (or null).
pub async fn claim(c: &Client, url: &str, worker: &str) -> (StatusCode, Value) {
    let r = c
        .post(format!("{url}/v1/worker/claim?wait_s=0"))
        .bearer_auth(WORKER_TOKEN)
        .json(&json!({"worker_id": worker, "backends": ["cpu"]}))
        .send()
        .await
        .unwrap();
    let s = r.status();
    let body = if s == StatusCode::OK {
        r.json().await.unwrap()
    } else {
        Value::Null
    };
    (s, body)
}

/// POSTs `body` to the worker route `path`: the status and the answer.
pub async fn worker_post(c: &Client, url: &str, path: &str, body: Value) -> (StatusCode, Value) {
    let r = c
        .post(format!("{url}{path}"))
        .bearer_auth(WORKER_TOKEN)
        .json(&body)
        .send()
        .await
        .unwrap();
    let s = r.status();
    (s, r.json().await.unwrap_or(Value::Null))
}

/// `POST /v1/jobs` with `body`: the status and the answer.
pub async fn post_job(c: &Client, url: &str, body: &Value) -> (StatusCode, Value) {
    let r = c
        .post(format!("{url}/v1/jobs"))
        .json(body)
        .send()
        .await
        .unwrap_or_else(|e| panic!("{e}"));
    let status = r.status();
    (status, r.json().await.unwrap_or_else(|e| panic!("{e}")))
}

/// The job `id` as `GET /v1/jobs/{id}` answers it.
pub async fn job(c: &Client, url: &str, id: &str) -> Value {
    c.get(format!("{url}/v1/jobs/{id}"))
        .send()
        .await
        .unwrap()
        .json()
        .await
        .unwrap()
}

/// PUTs artifact `name` of `job`: the status and the body.
pub async fn put_artifact(
    c: &Client,
    url: &str,
    job: &str,
    token: &str,
    name: &str,
    body: impl Into<reqwest::Body>,
) -> (StatusCode, Value) {
    let r = c
        .put(format!("{url}/v1/worker/jobs/{job}/artifacts/{name}"))
        .bearer_auth(WORKER_TOKEN)
        .header("x-lease-token", token)
        .body(body)
        .send()
        .await
        .unwrap();
    let s = r.status();
    (s, r.json().await.unwrap_or(Value::Null))
}

/// GETs artifact `name` of `job`, with a `Range` header if given.
pub async fn get_artifact(
    c: &Client,
    url: &str,
    job: &str,
    name: &str,
    range: Option<&str>,
) -> (StatusCode, Vec<u8>) {
    let mut rb = c.get(format!("{url}/v1/jobs/{job}/artifacts/{name}"));
    if let Some(r) = range {
        rb = rb.header("range", r);
    }
    let r = rb.send().await.unwrap();
    let s = r.status();
    (s, r.bytes().await.unwrap().to_vec())
}

pub async fn list_artifacts(c: &Client, url: &str, job: &str) -> Vec<Value> {
    let r = c
        .get(format!("{url}/v1/jobs/{job}/artifacts"))
        .send()
        .await
        .unwrap();
    assert_eq!(r.status(), StatusCode::OK);
    r.json().await.unwrap()
}

pub fn sha256_hex(bytes: &[u8]) -> String {
    use sha2::Digest;
    hex::encode(sha2::Sha256::digest(bytes))
}

/// Files under `dir`, recursively (empty when it does not exist).
pub fn files_under(dir: &std::path::Path) -> Vec<std::path::PathBuf> {
    let mut out = Vec::new();
    let Ok(rd) = std::fs::read_dir(dir) else {
        return out;
    };
    for e in rd.flatten() {
        let p = e.path();
        if p.is_dir() {
            out.extend(files_under(&p));
        } else {
            out.push(p);
        }
    }
    out
}
