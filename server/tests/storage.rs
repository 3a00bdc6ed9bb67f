//! Storage through real HTTP against the local-folder store: temp files of
//! abandoned uploads, the bound on uploads validated at once, artifact name
//! collisions, crash-consistent replaces, a job's artifact byte bound, the
//! orphan sweep, and the workers' download of a deleted model.

mod support;

use std::io::Write as _;
use std::time::{Duration, Instant};

use reqwest::{Client, StatusCode};
use serde_json::Value;
use support::*;

/// Polls `cond` every 5 ms until it holds or `limit` passes.
async fn wait_for(limit: Duration, mut cond: impl FnMut() -> bool) -> bool {
    let t0 = Instant::now();
    while t0.elapsed() < limit {
        if cond() {
            return true;
        }
        tokio::time::sleep(Duration::from_millis(5)).await;
    }
    cond()
}

/// An open mesh of `n` separate triangles: valid, and slow enough to
/// validate (3 edge keys each, sorted) that a client can leave meanwhile.
fn many_triangles(n: usize) -> Vec<u8> {
    let mut b = vec![0u8; 80];
    b.extend_from_slice(&(n as u32).to_le_bytes());
    for i in 0..n {
        let x = (i % 1000) as f32;
        let y = (i / 1000) as f32;
        b.extend_from_slice(&[0u8; 12]);
        for v in [[x, y, 0.0], [x + 0.5, y, 0.0], [x, y + 0.5, 1.0]] {
            for c in v {
                b.extend_from_slice(&f32::to_le_bytes(c));
            }
        }
        b.extend_from_slice(&[0u8; 2]);
    }
    b
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_client_gone_during_validation_leaves_no_temp_file() {
    let dir = tempfile::tempdir().unwrap();
    let s = start(dir.path(), |_| {}).await;
    let stl = many_triangles(2_000_000);
    let tmp = dir.path().join("tmp");
    let mut sock = std::net::TcpStream::connect(s.addr()).unwrap();
    write!(
        sock,
        "POST /v1/models HTTP/1.1\r\nHost: {}\r\nContent-Type: application/octet-stream\r\n\
         Content-Length: {}\r\n\r\n",
        s.addr(),
        stl.len()
    )
    .unwrap();
    sock.write_all(&stl).unwrap();
    // The whole body is in the temp file: the server validates now. Leave.
    let full = stl.len() as u64;
    let received = wait_for(Duration::from_secs(30), || {
        files_under(&tmp)
            .iter()
            .any(|f| f.metadata().map(|m| m.len()).ok() == Some(full))
    })
    .await;
    assert!(received, "the upload never reached the temp folder");
    sock.shutdown(std::net::Shutdown::Both).unwrap();
    drop(sock);
    let cleaned = wait_for(Duration::from_secs(20), || files_under(&tmp).is_empty()).await;
    let models: Value = Client::new()
        .get(format!("{}/v1/models", s.url()))
        .send()
        .await
        .unwrap()
        .json()
        .await
        .unwrap();
    assert_eq!(
        models["models"].as_array().unwrap().len(),
        0,
        "the validation finished before the client left; the test needs a larger model"
    );
    assert!(
        cleaned,
        "the abandoned upload is still in tmp/: {:?}",
        files_under(&tmp)
    );
    s.shutdown().await.unwrap();
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn uploads_beyond_the_concurrency_bound_get_503_with_retry_after() {
    let dir = tempfile::tempdir().unwrap();
    let s = start(dir.path(), |c| c.storage.max_concurrent_uploads = 1).await;
    let (c, url) = (Client::new(), s.url());
    // One upload in flight: its body arrives slowly, through a channel.
    let stl = binary_stl(&cube(3.0));
    let (tx, rx) = tokio::sync::mpsc::channel::<Result<Vec<u8>, std::io::Error>>(4);
    tx.send(Ok(stl[..100].to_vec())).await.unwrap();
    let body = reqwest::Body::wrap_stream(tokio_stream_of(rx));
    let slow = tokio::spawn({
        let (c, url) = (c.clone(), url.clone());
        async move {
            c.post(format!("{url}/v1/models?name=slow"))
                .header("content-type", "application/octet-stream")
                .body(body)
                .send()
                .await
                .unwrap()
                .status()
        }
    });
    let tmp = dir.path().join("tmp");
    assert!(wait_for(Duration::from_secs(10), || !files_under(&tmp).is_empty()).await);

    let r = c
        .post(format!("{url}/v1/models?name=second"))
        .header("content-type", "application/octet-stream")
        .body(binary_stl(&cube(4.0)))
        .send()
        .await
        .unwrap();
    assert_eq!(r.status(), StatusCode::SERVICE_UNAVAILABLE);
    let retry: u64 = r.headers()["retry-after"]
        .to_str()
        .unwrap()
        .parse()
        .unwrap();
    assert!(retry >= 1);
    let e: Value = r.json().await.unwrap();
    assert_eq!(e["error"]["code"], "not_ready");

    tx.send(Ok(stl[100..].to_vec())).await.unwrap();
    drop(tx);
    assert_eq!(slow.await.unwrap(), StatusCode::CREATED);
    // The permit came back with the answer.
    upload_cube(&c, &url, 4.0).await;
    s.shutdown().await.unwrap();
}

/// A stream of the channel's items (reqwest needs `TryStream + Send`).
fn tokio_stream_of(
    mut rx: tokio::sync::mpsc::Receiver<Result<Vec<u8>, std::io::Error>>,
) -> impl futures::Stream<Item = Result<Vec<u8>, std::io::Error>> + Send + 'static {
    futures::stream::poll_fn(move |cx| rx.poll_recv(cx))
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn nesting_artifact_names_are_a_409_either_way() {
    let dir = tempfile::tempdir().unwrap();
    let s = start(dir.path(), |_| {}).await;
    let (c, url) = (Client::new(), s.url());
    let (_, id, token) = running_job(&c, &url).await;
    let put = |name: &'static str| {
        let (c, url, id, token) = (c.clone(), url.clone(), id.clone(), token.clone());
        async move { put_artifact(&c, &url, &id, &token, name, "x").await }
    };
    assert_eq!(put("a/b/c").await.0, StatusCode::CREATED);
    let (st, e) = put("a/b/c/d").await;
    assert_eq!(st, StatusCode::CONFLICT, "{e}");
    assert_eq!(e["error"]["code"], "conflict");
    assert_eq!(e["error"]["details"]["conflicts_with"], "a/b/c");

    assert_eq!(put("x/y/z").await.0, StatusCode::CREATED);
    let (st, e) = put("x/y").await;
    assert_eq!(st, StatusCode::CONFLICT, "{e}");
    assert_eq!(e["error"]["details"]["conflicts_with"], "x/y/z");
    // Names that only share a beginning do not nest.
    assert_eq!(put("a/b/cd").await.0, StatusCode::CREATED);
    assert_eq!(put("a/b/c").await.0, StatusCode::OK);

    let names: Vec<_> = list_artifacts(&c, &url, &id)
        .await
        .iter()
        .map(|a| a["name"].as_str().unwrap().to_string())
        .collect();
    assert_eq!(names, ["a/b/c", "a/b/cd", "x/y/z"]);
    s.shutdown().await.unwrap();
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_deleted_models_stl_is_404_for_workers() {
    let dir = tempfile::tempdir().unwrap();
    let s = start(dir.path(), |_| {}).await;
    let (c, url) = (Client::new(), s.url());
    let m = upload_cube(&c, &url, 2.0).await;
    let id = m["id"].as_str().unwrap();
    let stl = |c: &Client| {
        c.get(format!("{url}/v1/worker/models/{id}/stl"))
            .bearer_auth(WORKER_TOKEN)
            .send()
    };
    assert_eq!(stl(&c).await.unwrap().status(), StatusCode::OK);
    let r = c
        .delete(format!("{url}/v1/models/{id}"))
        .send()
        .await
        .unwrap();
    assert_eq!(r.status(), StatusCode::NO_CONTENT);
    let r = stl(&c).await.unwrap();
    assert_eq!(r.status(), StatusCode::NOT_FOUND);
    let e: Value = r.json().await.unwrap();
    assert_eq!(e["error"]["code"], "not_found");
    s.shutdown().await.unwrap();
}

/// Makes every UPDATE of an artifact row fail (`on`), or no longer: the
/// crash between "stored" and "committed", made to happen, on either database.
async fn artifact_updates_fail(dir: &std::path::Path, on: bool) {
    use sqlx::Connection;
    match support::db::database_url_for(dir).await {
        None => {
            let db = dir.join("aerosph.db");
            let mut c = sqlx::SqliteConnection::connect(&format!("sqlite://{}", db.display()))
                .await
                .unwrap();
            let sql = if on {
                "CREATE TRIGGER simulated_crash BEFORE UPDATE ON artifacts \
                 BEGIN SELECT RAISE(ABORT, 'simulated crash before the commit'); END"
            } else {
                "DROP TRIGGER simulated_crash"
            };
            sqlx::raw_sql(sql).execute(&mut c).await.unwrap();
            c.close().await.unwrap();
        }
        Some(url) => {
            let mut c = sqlx::PgConnection::connect(&url).await.unwrap();
            let sql = if on {
                "CREATE FUNCTION simulated_crash() RETURNS trigger LANGUAGE plpgsql AS \
                 $$ BEGIN RAISE EXCEPTION 'simulated crash before the commit'; END $$; \
                 CREATE TRIGGER simulated_crash BEFORE UPDATE ON artifacts \
                 FOR EACH ROW EXECUTE FUNCTION simulated_crash();"
            } else {
                "DROP TRIGGER simulated_crash ON artifacts; DROP FUNCTION simulated_crash();"
            };
            sqlx::raw_sql(sql).execute(&mut c).await.unwrap();
            c.close().await.unwrap();
        }
    }
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_replace_whose_commit_fails_keeps_the_old_artifact_whole() {
    let dir = tempfile::tempdir().unwrap();
    let s = start(dir.path(), |_| {}).await;
    let (c, url) = (Client::new(), s.url());
    let (_, id, token) = running_job(&c, &url).await;
    let old = b"{\"version\": 1}".to_vec();
    let (st, _) = put_artifact(&c, &url, &id, &token, "summary.json", old.clone()).await;
    assert_eq!(st, StatusCode::CREATED);

    // The database refuses the row's update: the crash between "stored" and
    // "committed", made to happen.
    artifact_updates_fail(dir.path(), true).await;
    let (st, _) = put_artifact(&c, &url, &id, &token, "summary.json", "{\"version\": 2}").await;
    assert_eq!(st, StatusCode::INTERNAL_SERVER_ERROR);
    artifact_updates_fail(dir.path(), false).await;

    let (st, body) = get_artifact(&c, &url, &id, "summary.json", None).await;
    assert_eq!(st, StatusCode::OK);
    assert_eq!(body, old);
    let listed = list_artifacts(&c, &url, &id).await;
    assert_eq!(listed[0]["sha256"], sha256_hex(&body));
    assert_eq!(listed[0]["bytes"], body.len());
    // The refused version's object went too.
    let files = files_under(&dir.path().join("jobs").join(&id));
    assert_eq!(files.len(), 1, "{files:?}");

    // A replace that commits switches to the new bytes and drops the old.
    let new = b"{\"version\": 3}".to_vec();
    let (st, _) = put_artifact(&c, &url, &id, &token, "summary.json", new.clone()).await;
    assert_eq!(st, StatusCode::OK);
    assert_eq!(
        get_artifact(&c, &url, &id, "summary.json", None).await.1,
        new
    );
    let files = files_under(&dir.path().join("jobs").join(&id));
    assert_eq!(files.len(), 1, "{files:?}");
    s.shutdown().await.unwrap();
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_jobs_artifacts_are_bounded_in_total_bytes() {
    let dir = tempfile::tempdir().unwrap();
    let s = start(dir.path(), |c| c.storage.max_job_artifact_bytes = 1000).await;
    let (c, url) = (Client::new(), s.url());
    let (_, id, token) = running_job(&c, &url).await;
    let put = |name: &'static str, n: usize, streamed: bool| {
        let (c, url, id, token) = (c.clone(), url.clone(), id.clone(), token.clone());
        async move {
            let body = if streamed {
                // No Content-Length: the streamed receive must count.
                reqwest::Body::wrap_stream(futures::stream::iter([Ok::<_, std::io::Error>(
                    vec![b'x'; n],
                )]))
            } else {
                vec![b'x'; n].into()
            };
            put_artifact(&c, &url, &id, &token, name, body).await
        }
    };
    assert_eq!(put("a.bin", 600, false).await.0, StatusCode::CREATED);
    let (st, e) = put("b.bin", 600, false).await;
    assert_eq!(st, StatusCode::PAYLOAD_TOO_LARGE, "{e}");
    assert_eq!(e["error"]["code"], "payload_too_large");
    let (st, e) = put("b.bin", 600, true).await;
    assert_eq!(st, StatusCode::PAYLOAD_TOO_LARGE, "{e}");
    // A replace counts only its own new size.
    assert_eq!(put("a.bin", 900, false).await.0, StatusCode::OK);
    assert_eq!(put("b.bin", 100, true).await.0, StatusCode::CREATED);
    assert_eq!(
        put("c.bin", 1, false).await.0,
        StatusCode::PAYLOAD_TOO_LARGE
    );
    let total: u64 = list_artifacts(&c, &url, &id)
        .await
        .iter()
        .map(|a| a["bytes"].as_u64().unwrap())
        .sum();
    assert_eq!(total, 1000);
    s.shutdown().await.unwrap();
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn objects_no_row_names_are_swept_at_start() {
    let dir = tempfile::tempdir().unwrap();
    let s = start(dir.path(), |_| {}).await;
    let (c, url) = (Client::new(), s.url());
    let (_, id, token) = running_job(&c, &url).await;
    let (st, _) = put_artifact(&c, &url, &id, &token, "snapshots/0.png", "kept").await;
    assert_eq!(st, StatusCode::CREATED);
    s.shutdown().await.unwrap();

    // A version a crash left behind two days ago, and one of a moment ago
    // (its upload may still be committing on another server).
    let job_dir = dir.path().join("jobs").join(&id).join("snapshots");
    let stale = job_dir.join("0.png@0192d6e0aaaa7000800000000000dead");
    let fresh = job_dir.join("1.png@0192d6e0aaaa7000800000000000beef");
    std::fs::write(&stale, "left by a crash").unwrap();
    std::fs::write(&fresh, "being committed").unwrap();
    let two_days_ago = std::time::SystemTime::now() - Duration::from_secs(2 * 86400);
    std::fs::File::options()
        .write(true)
        .open(&stale)
        .unwrap()
        .set_modified(two_days_ago)
        .unwrap();

    let s = start(dir.path(), |_| {}).await;
    let url = s.url();
    assert!(
        wait_for(Duration::from_secs(10), || !stale.exists()).await,
        "the stale orphan is still there"
    );
    assert!(fresh.exists());
    let (st, body) = get_artifact(&c, &url, &id, "snapshots/0.png", None).await;
    assert_eq!((st, body.as_slice()), (StatusCode::OK, &b"kept"[..]));
    s.shutdown().await.unwrap();
}
