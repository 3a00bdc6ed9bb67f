//! The server with `--object-store-url s3://…` against a real S3-compatible
//! server, moto's `moto_server` (PyPI `moto[server]`, installed into
//! tests/.venv by tests/run.sh), started here on a free port: model upload,
//! the worker's STL download, the estimate of a stored model, artifact
//! upload (one part and multipart), replace, ranged download and list, and
//! deletes, all through real HTTP; the bucket's listing shows what is kept.
//!
//! SKIPPED where `moto_server` is missing (`AEROSPH_MOTO_SERVER`, else
//! tests/.venv/bin/moto_server), a failure where CI=true.

mod support;

use std::path::PathBuf;
use std::process::{Child, Command, Stdio};
use std::time::{Duration, Instant};

use reqwest::{Client, StatusCode};
use serde_json::{Value, json};
use support::*;

const BUCKET: &str = "aerosph-test";

fn moto_binary() -> Option<PathBuf> {
    let p = match std::env::var_os("AEROSPH_MOTO_SERVER") {
        Some(p) => PathBuf::from(p),
        None => PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../tests/.venv/bin/moto_server"),
    };
    p.exists().then_some(p)
}

/// The moto process; killed when dropped.
struct Moto {
    child: Child,
    url: String,
}

impl Drop for Moto {
    fn drop(&mut self) {
        let _ = self.child.kill();
        let _ = self.child.wait();
    }
}

async fn start_moto(bin: &PathBuf) -> Moto {
    let port = std::net::TcpListener::bind("127.0.0.1:0")
        .unwrap()
        .local_addr()
        .unwrap()
        .port();
    let child = Command::new(bin)
        .args(["-H", "127.0.0.1", "-p", &port.to_string()])
        .stdout(Stdio::null())
        .stderr(Stdio::null())
        .spawn()
        .expect("moto_server starts");
    let moto = Moto {
        child,
        url: format!("http://127.0.0.1:{port}"),
    };
    let t0 = Instant::now();
    loop {
        if let Ok(r) = Client::new().get(format!("{}/", moto.url)).send().await
            && r.status().is_success()
        {
            return moto;
        }
        assert!(
            t0.elapsed() < Duration::from_secs(60),
            "moto_server did not answer on {}",
            moto.url
        );
        tokio::time::sleep(Duration::from_millis(200)).await;
    }
}

/// Keys in the bucket (moto does not check signatures, so a plain GET lists).
async fn bucket_keys(moto: &Moto) -> Vec<String> {
    let xml = Client::new()
        .get(format!("{}/{BUCKET}?list-type=2", moto.url))
        .send()
        .await
        .unwrap()
        .text()
        .await
        .unwrap();
    xml.split("<Key>")
        .skip(1)
        .filter_map(|s| s.split("</Key>").next())
        .map(str::to_string)
        .collect()
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn models_and_artifacts_live_in_an_s3_bucket() {
    let Some(bin) = moto_binary() else {
        if std::env::var("CI").as_deref() == Ok("true") {
            panic!("moto_server is missing (tests/run.sh installs it into tests/.venv)");
        }
        eprintln!("SKIPPED: moto_server not found; run tests/run.sh's dependency step");
        return;
    };
    let moto = start_moto(&bin).await;
    let r = Client::new()
        .put(format!("{}/{BUCKET}", moto.url))
        .send()
        .await
        .unwrap();
    assert!(
        r.status().is_success(),
        "creating the bucket: {}",
        r.status()
    );
    // SAFETY: this test binary has this one test; nothing else reads the
    // environment concurrently.
    unsafe {
        std::env::set_var("AWS_ENDPOINT", &moto.url);
        std::env::set_var("AWS_ALLOW_HTTP", "true");
        std::env::set_var("AWS_ACCESS_KEY_ID", "test");
        std::env::set_var("AWS_SECRET_ACCESS_KEY", "test");
        std::env::set_var("AWS_REGION", "us-east-1");
    }
    let dir = tempfile::tempdir().unwrap();
    let s = start(dir.path(), |c| {
        c.storage.object_store_url = Some(format!("s3://{BUCKET}/svc"));
    })
    .await;
    let (c, url) = (Client::new(), s.url());

    // Model upload → the bucket; the worker's download and the estimate read it there.
    let (model, id, token) = running_job(&c, &url).await;
    let sha = model["sha256"].as_str().unwrap();
    let keys = bucket_keys(&moto).await;
    assert!(keys.contains(&format!("svc/models/{sha}.stl")), "{keys:?}");
    let stl = c
        .get(format!(
            "{url}/v1/worker/models/{}/stl",
            model["id"].as_str().unwrap()
        ))
        .bearer_auth(WORKER_TOKEN)
        .send()
        .await
        .unwrap();
    assert_eq!(stl.status(), StatusCode::OK);
    assert_eq!(stl.bytes().await.unwrap().to_vec(), binary_stl(&cube(10.0)));
    let r = c
        .post(format!("{url}/v1/jobs/estimate"))
        .json(
            &json!({"model_id": model["id"], "wind": {"speed_m_s": 10.0, "direction_deg": 270.0},
            "duration_s": 1.0}),
        )
        .send()
        .await
        .unwrap();
    assert_eq!(r.status(), StatusCode::OK);

    // A multipart-sized artifact (parts of 8 MiB), then a ranged read from its middle.
    let big: Vec<u8> = (0..20u32 << 20).map(|i| (i % 251) as u8).collect();
    let (st, info) = put_artifact(&c, &url, &id, &token, "result.mcap", big.clone()).await;
    assert_eq!(st, StatusCode::CREATED, "{info}");
    assert_eq!(info["sha256"], sha256_hex(&big));
    let (st, part) =
        get_artifact(&c, &url, &id, "result.mcap", Some("bytes=9437180-9437199")).await;
    assert_eq!(st, StatusCode::PARTIAL_CONTENT);
    assert_eq!(part, big[9437180..9437200]);
    let (st, whole) = get_artifact(&c, &url, &id, "result.mcap", None).await;
    assert_eq!(st, StatusCode::OK);
    assert_eq!(sha256_hex(&whole), sha256_hex(&big));

    // A replace: the new bytes, one object left for the name.
    let (st, _) = put_artifact(&c, &url, &id, &token, "summary.json", "{\"v\":1}").await;
    assert_eq!(st, StatusCode::CREATED);
    let (st, _) = put_artifact(&c, &url, &id, &token, "summary.json", "{\"v\":2}").await;
    assert_eq!(st, StatusCode::OK);
    let (st, body) = get_artifact(&c, &url, &id, "summary.json", Some("bytes=-2")).await;
    assert_eq!(
        (st, body.as_slice()),
        (StatusCode::PARTIAL_CONTENT, &b"2}"[..])
    );
    let listed: Vec<Value> = list_artifacts(&c, &url, &id).await;
    let names: Vec<_> = listed.iter().map(|a| a["name"].as_str().unwrap()).collect();
    assert_eq!(names, ["result.mcap", "summary.json"]);
    assert_eq!(listed[1]["sha256"], sha256_hex(b"{\"v\":2}"));
    let job_keys: Vec<_> = bucket_keys(&moto)
        .await
        .into_iter()
        .filter(|k| k.starts_with(&format!("svc/jobs/{id}/")))
        .collect();
    assert_eq!(job_keys.len(), 2, "{job_keys:?}");
    // The same 409 rule as the local store.
    let (st, _) = put_artifact(&c, &url, &id, &token, "summary.json/x", "x").await;
    assert_eq!(st, StatusCode::CONFLICT);

    // Nothing of it landed in the local data folder; temp files are gone.
    assert!(files_under(&dir.path().join("models")).is_empty());
    assert!(files_under(&dir.path().join("jobs")).is_empty());
    assert!(files_under(&dir.path().join("tmp")).is_empty());

    // Deleting the finished job's model removes its object.
    let (st, _) = (
        c.post(format!("{url}/v1/worker/jobs/{id}/complete"))
            .bearer_auth(WORKER_TOKEN)
            .json(&json!({"lease_token": token}))
            .send()
            .await
            .unwrap()
            .status(),
        (),
    );
    assert_eq!(st, StatusCode::OK);
    let r = c
        .delete(format!("{url}/v1/models/{}", model["id"].as_str().unwrap()))
        .send()
        .await
        .unwrap();
    assert_eq!(r.status(), StatusCode::NO_CONTENT);
    assert!(
        !bucket_keys(&moto)
            .await
            .contains(&format!("svc/models/{sha}.stl"))
    );
    s.shutdown().await.unwrap();
}
