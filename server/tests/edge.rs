//! The HTTP edge against hostile and careless clients, through real HTTP
//! (reqwest, or a raw TCP socket where a well-behaved client cannot show
//! the fault): bounded `/metrics` labels, header and body timeouts, the
//! Host and Origin checks, and the scenario's snapshot bound.

use std::time::{Duration, Instant};

mod support;

use reqwest::{Client, Method, StatusCode};
use serde_json::{Value, json};
use tokio::io::{AsyncReadExt, AsyncWriteExt};
use tokio::net::TcpStream;

use support::{cube_stl, start};

async fn models(c: &Client, url: &str) -> Vec<Value> {
    let r = c.get(format!("{url}/v1/models")).send().await.unwrap();
    assert_eq!(r.status(), StatusCode::OK);
    let v: Value = r.json().await.unwrap();
    v["models"].as_array().cloned().unwrap_or_default()
}

async fn error_code(r: reqwest::Response) -> String {
    let v: Value = r.json().await.unwrap();
    v["error"]["code"].as_str().unwrap_or("").to_string()
}

/// Reads from `s` until EOF, an error or `limit`: what arrived, and
/// whether the server ended the connection within the limit.
async fn read_until_closed(s: &mut TcpStream, limit: Duration) -> (String, bool) {
    let mut got = Vec::new();
    let mut buf = [0u8; 4096];
    let deadline = Instant::now() + limit;
    loop {
        let left = deadline.saturating_duration_since(Instant::now());
        match tokio::time::timeout(left, s.read(&mut buf)).await {
            Err(_) => return (String::from_utf8_lossy(&got).into_owned(), false),
            Ok(Ok(0)) | Ok(Err(_)) => return (String::from_utf8_lossy(&got).into_owned(), true),
            Ok(Ok(n)) => got.extend_from_slice(&buf[..n]),
        }
    }
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn metrics_stay_small_under_odd_methods_and_random_paths() {
    let dir = tempfile::tempdir().unwrap();
    let server = start(dir.path(), |_| {}).await;
    let (c, url) = (Client::new(), server.url());
    for i in 0..300 {
        let odd = Method::from_bytes(format!("M{i:03}{}", "X".repeat(400)).as_bytes()).unwrap();
        let path = if i % 2 == 0 {
            "/healthz".to_string()
        } else {
            format!("/no/such/path/{i}-{}", "p".repeat(100))
        };
        let r = c.request(odd, format!("{url}{path}")).send().await.unwrap();
        assert!(r.status().is_client_error(), "{}", r.status());
    }
    for i in 0..100 {
        let r = c.get(format!("{url}/random-{i}")).send().await.unwrap();
        assert_eq!(r.status(), StatusCode::NOT_FOUND);
    }
    let text = c
        .get(format!("{url}/metrics"))
        .send()
        .await
        .unwrap()
        .text()
        .await
        .unwrap();
    assert!(
        text.len() < 32 * 1024,
        "/metrics is {} bytes after 400 odd requests",
        text.len()
    );
    assert!(
        !text.contains("XXXX") && !text.contains("random-"),
        "{text}"
    );
    let count_of = |labels: &str| {
        text.lines()
            .find(|l| l.starts_with(&format!("aerosph_http_requests_total{{{labels}}}")))
            .and_then(|l| l.rsplit(' ').next())
            .and_then(|n| n.parse::<u64>().ok())
    };
    assert_eq!(
        count_of(r#"method="other",route="/healthz",status="405""#),
        Some(150),
        "{text}"
    );
    assert_eq!(
        count_of(r#"method="other",route="unmatched",status="404""#),
        Some(150),
        "{text}"
    );
    assert_eq!(
        count_of(r#"method="GET",route="unmatched",status="404""#),
        Some(100),
        "{text}"
    );
    server.shutdown().await.unwrap();
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_scenario_that_would_fill_the_disk_is_refused() {
    let dir = tempfile::tempdir().unwrap();
    let server = start(dir.path(), |_| {}).await;
    let (c, url) = (Client::new(), server.url());
    let r = c
        .post(format!("{url}/v1/models?name=cube"))
        .body(cube_stl())
        .send()
        .await
        .unwrap();
    assert_eq!(r.status(), StatusCode::CREATED);
    let model: Value = r.json().await.unwrap();
    let job = |duration: f64, interval: f64| {
        json!({"model_id": model["id"], "wind": {"speed_m_s": 10.0, "direction_deg": 270.0},
               "duration_s": duration, "outputs": {"snapshot_interval_s": interval}})
    };
    for (duration, interval) in [(86_400.0, 1e-9), (86_400.0, 1.0), (1.0, 0.001)] {
        let r = c
            .post(format!("{url}/v1/jobs"))
            .json(&job(duration, interval))
            .send()
            .await
            .unwrap();
        assert_eq!(r.status(), StatusCode::UNPROCESSABLE_ENTITY, "{interval}");
        let v: Value = r.json().await.unwrap();
        assert_eq!(
            v["error"]["details"]["field"], "outputs.snapshot_interval_s",
            "{v}"
        );
    }
    let list: Value = c
        .get(format!("{url}/v1/jobs"))
        .send()
        .await
        .unwrap()
        .json()
        .await
        .unwrap();
    assert_eq!(list["jobs"].as_array().map(Vec::len), Some(0), "{list}");
    let r = c
        .post(format!("{url}/v1/jobs"))
        .json(&job(86_400.0, 8.64))
        .send()
        .await
        .unwrap();
    assert_eq!(r.status(), StatusCode::CREATED, "10⁴ snapshots are allowed");
    server.shutdown().await.unwrap();
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn drip_fed_headers_and_idle_connections_are_cut_off() {
    let dir = tempfile::tempdir().unwrap();
    let server = start(dir.path(), |c| {
        c.header_read_timeout = Duration::from_secs(1);
    })
    .await;
    // One header byte every 100 ms: 20 s for the whole head, never finished in time.
    let mut drip = TcpStream::connect(server.addr()).await.unwrap();
    drip.write_all(b"GET /healthz HTTP/1.1\r\nHost: 127.0.0.1\r\n")
        .await
        .unwrap();
    let (mut rd, mut wr) = drip.into_split();
    let feeder = tokio::spawn(async move {
        for b in b"X-Slow: ".iter().chain(&[b'a'; 200]) {
            if wr.write_all(&[*b]).await.is_err() {
                return;
            }
            tokio::time::sleep(Duration::from_millis(100)).await;
        }
    });
    let start = Instant::now();
    let mut got = Vec::new();
    let closed = tokio::time::timeout(Duration::from_secs(6), rd.read_to_end(&mut got)).await;
    assert!(
        closed.is_ok(),
        "a drip-fed head still open after {:?}",
        start.elapsed()
    );
    assert!(!String::from_utf8_lossy(&got).contains(" 200 "));
    feeder.abort();

    // A connection that sends nothing, and one idle after a request.
    let mut silent = TcpStream::connect(server.addr()).await.unwrap();
    let (_, closed) = read_until_closed(&mut silent, Duration::from_secs(6)).await;
    assert!(closed, "a silent connection is closed");
    let mut idle = TcpStream::connect(server.addr()).await.unwrap();
    let req = format!("GET /healthz HTTP/1.1\r\nHost: {}\r\n\r\n", server.addr());
    idle.write_all(req.as_bytes()).await.unwrap();
    let (text, closed) = read_until_closed(&mut idle, Duration::from_secs(6)).await;
    assert!(text.starts_with("HTTP/1.1 200"), "{text}");
    assert!(closed, "an idle keep-alive connection is closed");
    server.shutdown().await.unwrap();
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_stalled_upload_is_cut_off_and_a_slow_steady_one_succeeds() {
    let dir = tempfile::tempdir().unwrap();
    let server = start(dir.path(), |c| {
        c.body_idle_timeout = Duration::from_secs(1);
    })
    .await;
    let (c, url) = (Client::new(), server.url());
    let stl = cube_stl();

    // Headers, a tenth of the body, then nothing.
    let mut s = TcpStream::connect(server.addr()).await.unwrap();
    let head = format!(
        "POST /v1/models?name=stalled HTTP/1.1\r\nHost: {}\r\n\
         Content-Type: application/octet-stream\r\nContent-Length: {}\r\n\r\n",
        server.addr(),
        stl.len()
    );
    s.write_all(head.as_bytes()).await.unwrap();
    s.write_all(&stl[..68]).await.unwrap();
    let start = Instant::now();
    let (text, closed) = read_until_closed(&mut s, Duration::from_secs(6)).await;
    assert!(
        closed,
        "a stalled upload still open after {:?}: {text:?}",
        start.elapsed()
    );
    assert!(text.starts_with("HTTP/1.1 408"), "{text:?}");
    assert!(text.contains(r#""code":"timeout""#), "{text:?}");

    // A JSON body that stalls answers 408 with the error body.
    let mut s = TcpStream::connect(server.addr()).await.unwrap();
    let head = format!(
        "POST /v1/jobs HTTP/1.1\r\nHost: {}\r\nContent-Type: application/json\r\n\
         Content-Length: 100\r\n\r\n{{\"model_id\":",
        server.addr()
    );
    s.write_all(head.as_bytes()).await.unwrap();
    let (text, _) = read_until_closed(&mut s, Duration::from_secs(6)).await;
    assert!(text.starts_with("HTTP/1.1 408"), "{text:?}");
    assert!(text.contains(r#""code":"timeout""#), "{text:?}");

    // 50 bytes every 250 ms: about 3.5 s in all, no pause near the timeout.
    let chunks: Vec<Vec<u8>> = stl.chunks(50).map(<[u8]>::to_vec).collect();
    let body = futures::stream::unfold(chunks.into_iter(), |mut it| async move {
        let next = it.next()?;
        tokio::time::sleep(Duration::from_millis(250)).await;
        Some((Ok::<_, std::io::Error>(next), it))
    });
    let start = Instant::now();
    let r = c
        .post(format!("{url}/v1/models?name=steady"))
        .header("content-type", "application/octet-stream")
        .body(reqwest::Body::wrap_stream(body))
        .send()
        .await
        .unwrap();
    assert!(start.elapsed() > Duration::from_secs(2));
    assert_eq!(r.status(), StatusCode::CREATED);
    let names: Vec<_> = models(&c, &url)
        .await
        .iter()
        .map(|m| m["name"].as_str().unwrap_or("").to_string())
        .collect();
    assert_eq!(names, vec!["steady".to_string()]);
    server.shutdown().await.unwrap();
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn foreign_hosts_and_origins_cannot_drive_a_local_server() {
    let dir = tempfile::tempdir().unwrap();
    let server = start(dir.path(), |_| {}).await;
    let (c, url) = (Client::new(), server.url());
    let port = server.addr().port();
    let r = c
        .post(format!("{url}/v1/models?name=cube"))
        .body(cube_stl())
        .send()
        .await
        .unwrap();
    assert_eq!(r.status(), StatusCode::CREATED);
    let id = r.json::<Value>().await.unwrap()["id"]
        .as_str()
        .unwrap()
        .to_string();

    // DNS rebinding: the page's own name, resolved to 127.0.0.1.
    let evil_host = format!("evil.example:{port}");
    let r = c
        .get(format!("{url}/v1/models"))
        .header("host", &evil_host)
        .send()
        .await
        .unwrap();
    assert_eq!(r.status(), StatusCode::MISDIRECTED_REQUEST);
    assert_eq!(error_code(r).await, "misdirected_request");
    let r = c
        .delete(format!("{url}/v1/models/{id}"))
        .header("host", &evil_host)
        .send()
        .await
        .unwrap();
    assert_eq!(r.status(), StatusCode::MISDIRECTED_REQUEST);
    assert_eq!(models(&c, &url).await.len(), 1, "nothing was deleted");

    // A foreign page's fetch: refused, and no CORS header lets it read.
    let evil = "https://evil.example";
    let r = c
        .get(format!("{url}/v1/models"))
        .header("origin", evil)
        .send()
        .await
        .unwrap();
    assert_eq!(r.status(), StatusCode::FORBIDDEN);
    assert!(r.headers().get("access-control-allow-origin").is_none());
    // A "simple" cross-origin POST needs no preflight: it must not upload.
    let r = c
        .post(format!("{url}/v1/models?name=planted"))
        .header("origin", evil)
        .header("content-type", "text/plain")
        .body(cube_stl())
        .send()
        .await
        .unwrap();
    assert_eq!(r.status(), StatusCode::FORBIDDEN);
    let r = c
        .request(Method::OPTIONS, format!("{url}/v1/models/{id}"))
        .header("origin", evil)
        .header("access-control-request-method", "DELETE")
        .send()
        .await
        .unwrap();
    assert!(r.headers().get("access-control-allow-origin").is_none());
    assert_eq!(models(&c, &url).await.len(), 1, "nothing was planted");

    // This server's own names and origin (the dashboard) pass.
    for host in [format!("localhost:{port}"), format!("127.0.0.1:{port}")] {
        let r = c
            .get(format!("{url}/v1/models"))
            .header("host", &host)
            .header("origin", format!("http://{host}"))
            .send()
            .await
            .unwrap();
        assert_eq!(r.status(), StatusCode::OK, "{host}");
    }
    server.shutdown().await.unwrap();
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn configured_hosts_and_cors_origins_are_allowed() {
    let dir = tempfile::tempdir().unwrap();
    let server = start(dir.path(), |c| {
        c.allowed_hosts = vec!["aerosph.example.org".into()];
        c.cors_origins = vec!["https://Dash.Example.org/".into()];
    })
    .await;
    let (c, url) = (Client::new(), server.url());
    let r = c
        .get(format!("{url}/healthz"))
        .header("host", "aerosph.example.org")
        .send()
        .await
        .unwrap();
    assert_eq!(r.status(), StatusCode::OK);
    let r = c
        .get(format!("{url}/healthz"))
        .header("host", "other.example.org")
        .send()
        .await
        .unwrap();
    assert_eq!(r.status(), StatusCode::MISDIRECTED_REQUEST);
    let dash = "https://dash.example.org";
    let r = c
        .get(format!("{url}/v1/models"))
        .header("origin", dash)
        .send()
        .await
        .unwrap();
    assert_eq!(r.status(), StatusCode::OK);
    assert_eq!(r.headers()["access-control-allow-origin"], dash);
    let r = c
        .request(Method::OPTIONS, format!("{url}/v1/models"))
        .header("origin", dash)
        .header("access-control-request-method", "POST")
        .send()
        .await
        .unwrap();
    assert_eq!(r.headers()["access-control-allow-origin"], dash);
    let r = c
        .get(format!("{url}/v1/models"))
        .header("origin", "https://evil.example")
        .send()
        .await
        .unwrap();
    assert_eq!(r.status(), StatusCode::FORBIDDEN);
    assert!(r.headers().get("access-control-allow-origin").is_none());
    server.shutdown().await.unwrap();
}
