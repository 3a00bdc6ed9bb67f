//! Several servers on one Postgres database (and one data folder), through
//! real HTTP: claims raced through both never share a job, a long-poll and
//! an SSE stream on one server wake for changes made through the other
//! (LISTEN/NOTIFY, well before the streams' own re-reads), and two servers'
//! reapers requeue an expired lease once. Runs where
//! `AEROSPH_TEST_DATABASE_URL` is set (tests/run.sh's Postgres pass).

mod support;

use std::collections::BTreeSet;
use std::time::{Duration, Instant};

use aerosph_server::{Config, Server};
use futures::StreamExt;
use reqwest::{Client, StatusCode};
use serde_json::{Value, json};
use sqlx::Connection;
use support::cube_stl;

const WORKER_TOKEN: &str = "multi-worker-token-0123456789";

/// Two servers sharing a fresh Postgres database and `dir`; `None` (and a
/// SKIPPED line) without a test Postgres.
async fn two_servers(dir: &std::path::Path, lease_s: f64) -> Option<(Server, Server)> {
    let (a, b, _) = two_servers_on(dir, lease_s).await?;
    Some((a, b))
}

/// The same, with the database's URL.
async fn two_servers_on(dir: &std::path::Path, lease_s: f64) -> Option<(Server, Server, String)> {
    let Some(admin) = support::db::postgres_admin_url() else {
        println!("SKIPPED: AEROSPH_TEST_DATABASE_URL is not set");
        return None;
    };
    let url = support::db::fresh_postgres_database(&admin).await;
    let cfg = || {
        let mut cfg = Config::local(dir);
        cfg.listen = "127.0.0.1:0".parse().unwrap();
        cfg.workers = 0;
        cfg.worker_token = Some(WORKER_TOKEN.into());
        cfg.database_url = Some(url.clone());
        cfg.lease = Duration::from_secs_f64(lease_s);
        cfg
    };
    let a = aerosph_server::start(cfg()).await.expect("server A starts");
    let b = aerosph_server::start(cfg()).await.expect("server B starts");
    Some((a, b, url))
}

async fn upload_cube(c: &Client, url: &str) -> String {
    let r = c
        .post(format!("{url}/v1/models?name=cube"))
        .header("content-type", "application/octet-stream")
        .body(cube_stl())
        .send()
        .await
        .unwrap();
    assert!(r.status().is_success(), "upload: {}", r.status());
    let v: Value = r.json().await.unwrap();
    v["id"].as_str().unwrap().to_string()
}

async fn submit(c: &Client, url: &str, model: &str) -> String {
    let scenario = json!({"model_id": model, "wind": {"speed_m_s": 10.0, "direction_deg": 270.0},
        "duration_s": 1.0});
    let r = c
        .post(format!("{url}/v1/jobs"))
        .json(&scenario)
        .send()
        .await
        .unwrap();
    assert_eq!(r.status(), StatusCode::CREATED);
    let v: Value = r.json().await.unwrap();
    v["id"].as_str().unwrap().to_string()
}

async fn claim(c: &Client, url: &str, worker: &str, wait_s: f64) -> (StatusCode, Value) {
    let r = c
        .post(format!("{url}/v1/worker/claim?wait_s={wait_s}"))
        .bearer_auth(WORKER_TOKEN)
        .json(&json!({"worker_id": worker, "backends": ["cpu"]}))
        .send()
        .await
        .unwrap();
    let s = r.status();
    (s, r.json().await.unwrap_or(Value::Null))
}

async fn job(c: &Client, url: &str, id: &str) -> Value {
    let r = c.get(format!("{url}/v1/jobs/{id}")).send().await.unwrap();
    r.json().await.unwrap()
}

/// The (event, data) pairs of a finished job's whole stream.
async fn all_events(c: &Client, url: &str, id: &str) -> Vec<(String, Value)> {
    let text = tokio::time::timeout(Duration::from_secs(20), async {
        c.get(format!("{url}/v1/jobs/{id}/events"))
            .header("last-event-id", "0")
            .send()
            .await
            .unwrap()
            .text()
            .await
            .unwrap()
    })
    .await
    .expect("the stream of a finished job ends");
    text.split("\n\n")
        .filter_map(|block| {
            let ev = block.lines().find_map(|l| l.strip_prefix("event:"))?;
            let data = block.lines().find_map(|l| l.strip_prefix("data:"))?;
            Some((
                ev.trim().to_string(),
                serde_json::from_str(data.trim()).ok()?,
            ))
        })
        .collect()
}

#[tokio::test(flavor = "multi_thread", worker_threads = 4)]
async fn twelve_workers_racing_through_two_servers_claim_each_job_once() {
    let dir = tempfile::tempdir().unwrap();
    let Some((a, b)) = two_servers(dir.path(), 60.0).await else {
        return;
    };
    let c = Client::new();
    let model = upload_cube(&c, &a.url()).await;
    let mut jobs = BTreeSet::new();
    for i in 0..3 {
        let via = if i % 2 == 0 { a.url() } else { b.url() };
        jobs.insert(submit(&c, &via, &model).await);
    }
    let claims = (0..12).map(|w| {
        let c = c.clone();
        let url = if w % 2 == 0 { a.url() } else { b.url() };
        async move { claim(&c, &url, &format!("racer-{w}"), 0.0).await }
    });
    let results = futures::future::join_all(claims).await;
    let won: Vec<String> = results
        .iter()
        .filter(|(s, _)| *s == StatusCode::OK)
        .map(|(_, v)| v["job"]["id"].as_str().unwrap().to_string())
        .collect();
    assert!(
        results
            .iter()
            .all(|(s, _)| *s == StatusCode::OK || *s == StatusCode::NO_CONTENT),
        "every claim is answered 200 or 204: {results:?}"
    );
    assert_eq!(won.len(), 3, "three claims win: {won:?}");
    assert_eq!(won.iter().cloned().collect::<BTreeSet<_>>(), jobs);
    for id in &jobs {
        let j = job(&c, &b.url(), id).await;
        assert_eq!(j["state"], "running");
        assert_eq!(j["attempts"], 1, "claimed once: {j}");
    }
    a.shutdown().await.unwrap();
    b.shutdown().await.unwrap();
}

#[tokio::test(flavor = "multi_thread", worker_threads = 4)]
async fn a_claim_passes_over_a_job_another_claim_is_taking() {
    let dir = tempfile::tempdir().unwrap();
    let Some((a, b, db_url)) = two_servers_on(dir.path(), 60.0).await else {
        return;
    };
    let c = Client::new();
    let model = upload_cube(&c, &a.url()).await;
    let first = submit(&c, &a.url(), &model).await;
    let second = submit(&c, &a.url(), &model).await;
    // A claim in flight elsewhere: the oldest job's row, locked until rollback.
    let mut other = sqlx::PgConnection::connect(&db_url).await.unwrap();
    sqlx::query("BEGIN").execute(&mut other).await.unwrap();
    sqlx::query("SELECT id FROM jobs WHERE id = $1 FOR UPDATE")
        .bind(&first)
        .execute(&mut other)
        .await
        .unwrap();
    let won = tokio::time::timeout(Duration::from_secs(5), claim(&c, &b.url(), "passer", 0.0))
        .await
        .expect("the claim does not wait for the other transaction");
    assert_eq!(won.0, StatusCode::OK);
    assert_eq!(won.1["job"]["id"], second.as_str(), "it took the next job");
    sqlx::query("ROLLBACK").execute(&mut other).await.unwrap();
    let (s, v) = claim(&c, &a.url(), "later", 0.0).await;
    assert_eq!(s, StatusCode::OK);
    assert_eq!(v["job"]["id"], first.as_str());
    a.shutdown().await.unwrap();
    b.shutdown().await.unwrap();
}

#[tokio::test(flavor = "multi_thread", worker_threads = 4)]
async fn a_long_poll_on_one_server_wakes_for_a_submit_through_the_other() {
    let dir = tempfile::tempdir().unwrap();
    let Some((a, b)) = two_servers(dir.path(), 60.0).await else {
        return;
    };
    let c = Client::new();
    let model = upload_cube(&c, &a.url()).await;
    let poll = {
        let (c, url) = (c.clone(), b.url());
        tokio::spawn(async move {
            let t = Instant::now();
            (claim(&c, &url, "waiter", 20.0).await, t.elapsed())
        })
    };
    tokio::time::sleep(Duration::from_millis(500)).await;
    let id = submit(&c, &a.url(), &model).await;
    let ((status, body), waited) = poll.await.unwrap();
    assert_eq!(status, StatusCode::OK, "the long-poll on B won the job");
    assert_eq!(body["job"]["id"], id.as_str());
    // Without the notification B would answer 204 only after 20 s.
    assert!(waited < Duration::from_secs(5), "woke after {waited:?}");
    a.shutdown().await.unwrap();
    b.shutdown().await.unwrap();
}

#[tokio::test(flavor = "multi_thread", worker_threads = 4)]
async fn sse_on_one_server_sees_a_job_finished_through_the_other() {
    let dir = tempfile::tempdir().unwrap();
    let Some((a, b)) = two_servers(dir.path(), 60.0).await else {
        return;
    };
    let c = Client::new();
    let model = upload_cube(&c, &a.url()).await;
    let id = submit(&c, &a.url(), &model).await;
    let (s, claimed) = claim(&c, &a.url(), "w-a", 0.0).await;
    assert_eq!(s, StatusCode::OK);
    let token = claimed["lease_token"].as_str().unwrap().to_string();
    let mut stream = c
        .get(format!("{}/v1/jobs/{id}/events", b.url()))
        .send()
        .await
        .unwrap()
        .bytes_stream();
    // Read B's replay (queued, running), so the stream is waiting live.
    let mut seen = String::new();
    while !seen.contains("\"running\"") {
        let chunk = tokio::time::timeout(Duration::from_secs(10), stream.next())
            .await
            .expect("the replay arrives")
            .expect("the stream is open")
            .unwrap();
        seen.push_str(&String::from_utf8_lossy(&chunk));
    }
    let r = c
        .post(format!("{}/v1/worker/jobs/{id}/complete", a.url()))
        .bearer_auth(WORKER_TOKEN)
        .json(&json!({"lease_token": token, "summary": {"ok": true}}))
        .send()
        .await
        .unwrap();
    assert_eq!(r.status(), StatusCode::OK);
    let done = Instant::now();
    while !seen.contains("\"succeeded\"") {
        match tokio::time::timeout(Duration::from_secs(10), stream.next()).await {
            Ok(Some(chunk)) => seen.push_str(&String::from_utf8_lossy(&chunk.unwrap())),
            _ => panic!("B's stream ended or stalled before the terminal state: {seen}"),
        }
    }
    // B's stream re-reads by itself only every 5 s: this was the notification.
    assert!(
        done.elapsed() < Duration::from_secs(3),
        "B saw it after {:?}",
        done.elapsed()
    );
    a.shutdown().await.unwrap();
    b.shutdown().await.unwrap();
}

#[tokio::test(flavor = "multi_thread", worker_threads = 4)]
async fn two_reapers_requeue_an_expired_lease_once() {
    let dir = tempfile::tempdir().unwrap();
    let Some((a, b)) = two_servers(dir.path(), 0.5).await else {
        return;
    };
    let c = Client::new();
    let model = upload_cube(&c, &a.url()).await;
    let id = submit(&c, &a.url(), &model).await;
    let (s, _) = claim(&c, &b.url(), "vanishing", 0.0).await;
    assert_eq!(s, StatusCode::OK);
    // Both servers' reapers pass several times over the expired lease.
    let deadline = Instant::now() + Duration::from_secs(10);
    while job(&c, &a.url(), &id).await["state"] != "queued" {
        assert!(Instant::now() < deadline, "the lease was never reaped");
        tokio::time::sleep(Duration::from_millis(100)).await;
    }
    tokio::time::sleep(Duration::from_secs(2)).await;
    let j = job(&c, &b.url(), &id).await;
    assert_eq!(j["state"], "queued");
    assert_eq!(j["attempts"], 1, "one claim, counted once: {j}");
    let r = c
        .post(format!("{}/v1/jobs/{id}/cancel", b.url()))
        .send()
        .await
        .unwrap();
    assert_eq!(r.status(), StatusCode::ACCEPTED);
    let events = all_events(&c, &a.url(), &id).await;
    let states: Vec<&str> = events
        .iter()
        .filter(|(e, _)| e == "state")
        .map(|(_, d)| d["state"].as_str().unwrap())
        .collect();
    assert_eq!(states, ["queued", "running", "queued", "cancelled"]);
    let expiries = events
        .iter()
        .filter(|(e, d)| e == "log" && d["message"].as_str().unwrap().contains("expired"))
        .count();
    assert_eq!(expiries, 1, "one reaper handled the lease: {events:?}");
    a.shutdown().await.unwrap();
    b.shutdown().await.unwrap();
}

/// An upload's file commit on one server and a delete's file removal on
/// another exclude each other for one sha256 (Postgres advisory lock), and
/// a guard dropped without `release` (a client gone mid-request) frees it.
#[tokio::test(flavor = "multi_thread", worker_threads = 4)]
async fn model_file_locks_exclude_each_other_across_servers() {
    use aerosph_server::model_lock::ModelFiles;
    let Some(admin) = support::db::postgres_admin_url() else {
        println!("SKIPPED: AEROSPH_TEST_DATABASE_URL is not set");
        return;
    };
    let url = support::db::fresh_postgres_database(&admin).await;
    let dir = tempfile::tempdir().unwrap();
    let db_a = aerosph_server::db::open(Some(&url), dir.path())
        .await
        .unwrap();
    let db_b = aerosph_server::db::open(Some(&url), dir.path())
        .await
        .unwrap();
    let (files_a, files_b) = (ModelFiles::default(), ModelFiles::default());
    let sha = "0123456789abcdef".repeat(4);
    let other = "fedcba9876543210".repeat(4);

    let held = files_a.lock(&db_a, &sha).await.unwrap();
    let waiting = tokio::time::timeout(Duration::from_millis(400), files_b.lock(&db_b, &sha)).await;
    assert!(waiting.is_err(), "server B took the lock server A holds");
    let unrelated = tokio::time::timeout(Duration::from_secs(5), files_b.lock(&db_b, &other))
        .await
        .expect("another file's lock is free")
        .unwrap();
    unrelated.release().await;

    drop(held);
    let t = Instant::now();
    let taken = tokio::time::timeout(Duration::from_secs(5), files_b.lock(&db_b, &sha))
        .await
        .expect("a dropped guard frees the lock")
        .unwrap();
    println!("lock free {:?} after the drop", t.elapsed());
    taken.release().await;
    db_a.close().await;
    db_b.close().await;
}
