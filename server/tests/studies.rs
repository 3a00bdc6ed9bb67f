//! Comfort studies through real HTTP (API.md v1.1): the server in-process,
//! this test as client and as worker (claim, upload `fields/pedestrian.json`,
//! complete or fail). With `AEROSPH_TEST_DATABASE_URL` set each test runs on
//! its own Postgres database (tests/run.sh runs both).

mod support;

use std::time::Duration;

use aerosph_server::Server;
use aerosph_server::db::Db;
use reqwest::{Client, StatusCode};
use serde_json::{Value, json};

use support::{WORKER_TOKEN, worker_post as worker};

const ARTIFACTS: [&str; 6] = [
    "comfort.png",
    "report.csv",
    "report.json",
    "safety.png",
    "study.mcap",
    "wind_rose.png",
];

async fn start(dir: &std::path::Path) -> Server {
    support::start(dir, |_| {}).await
}

async fn cube_id(c: &Client, url: &str) -> String {
    let v = support::upload_cube(c, url, 10.0).await;
    v["id"].as_str().unwrap().to_string()
}

fn climate4() -> Value {
    let s = |d: f64, f: f64, a: f64| json!({"direction_deg": d, "frequency": f, "weibull_a_m_s": a, "weibull_k": 2.0});
    json!({"reference_height_m": 10.0, "sectors": [
        s(0.0, 0.2, 4.5), s(90.0, 0.2, 5.0), s(180.0, 0.25, 5.5), s(270.0, 0.35, 6.5)]})
}

fn study_body(model: &str) -> Value {
    json!({"model_id": model, "name": "cube, Lawson", "sectors": 4, "climate": climate4(),
           "criteria": "lawson_lddc",
           "areas": [{"name": "east", "min_m": [12.0, 0.0], "max_m": [18.0, 10.0]}],
           "scenario": {"wind": {"speed_m_s": 10.0}, "duration_s": 1.0,
                        "outputs": {"probes": [{"name": "corner", "position_m": [11.0, 11.0, 1.75]}]}}})
}

async fn post(c: &Client, url: &str, path: &str, body: &Value) -> (StatusCode, Value) {
    let r = c
        .post(format!("{url}{path}"))
        .json(body)
        .send()
        .await
        .unwrap();
    let s = r.status();
    (s, r.json().await.unwrap_or(Value::Null))
}

async fn get(c: &Client, url: &str, path: &str) -> Value {
    let r = c.get(format!("{url}{path}")).send().await.unwrap();
    assert_eq!(r.status(), StatusCode::OK, "{path}");
    r.json().await.unwrap()
}

/// Claims the next job: (job, lease token).
async fn claim(c: &Client, url: &str) -> (Value, String) {
    let (s, v) = worker(
        c,
        url,
        "/v1/worker/claim?wait_s=0",
        json!({"worker_id": "test/w0", "backends": ["cpu"]}),
    )
    .await;
    assert_eq!(s, StatusCode::OK, "a job to claim");
    let token = v["lease_token"].as_str().unwrap().to_string();
    (v["job"].clone(), token)
}

/// A pedestrian field around the cube for wind from `dir`: 15 × 15 cells
/// of 2 m from (−10, −10), solid inside the cube, faster on the cube's
/// flanks across the wind.
fn field(dir: f64, speed: f64) -> Value {
    let (n, cell) = (15u32, 2.0);
    let rad = dir.to_radians();
    let across = [rad.cos(), -rad.sin()];
    let mut v = Vec::new();
    for row in 0..n {
        for col in 0..n {
            let x = -10.0 + (col as f64 + 0.5) * cell;
            let y = -10.0 + (row as f64 + 0.5) * cell;
            if (0.0..10.0).contains(&x) && (0.0..10.0).contains(&y) {
                v.push(Value::Null);
                continue;
            }
            let off = ((x - 5.0) * across[0] + (y - 5.0) * across[1]).abs();
            let ratio = 0.6 + 0.5 * (-((off - 7.0) / 4.0).powi(2)).exp();
            v.push(json!(ratio * speed));
        }
    }
    json!({"version": 1, "wind_direction_deg": dir, "reference_speed_m_s": speed,
           "reference_height_m": 10.0, "height_m": 1.75, "origin_m": [-10.0, -10.0, 1.75],
           "u_axis": [1.0, 0.0, 0.0], "v_axis": [0.0, 1.0, 0.0], "cell_m": cell,
           "columns": n, "rows": n, "mean_speed_m_s": v, "samples": 4})
}

/// As the worker: claim, upload the job's pedestrian field, complete.
async fn run_one(c: &Client, url: &str) -> String {
    let (job, token) = claim(c, url).await;
    let id = job["id"].as_str().unwrap().to_string();
    let dir = job["scenario"]["wind"]["direction_deg"].as_f64().unwrap();
    let r = c
        .put(format!(
            "{url}/v1/worker/jobs/{id}/artifacts/fields/pedestrian.json"
        ))
        .bearer_auth(WORKER_TOKEN)
        .header("x-lease-token", &token)
        .body(field(dir, 10.0).to_string())
        .send()
        .await
        .unwrap();
    assert_eq!(r.status(), StatusCode::CREATED);
    let (s, _) = worker(
        c,
        url,
        &format!("/v1/worker/jobs/{id}/complete"),
        json!({"lease_token": token, "summary": {}}),
    )
    .await;
    assert_eq!(s, StatusCode::OK);
    id
}

/// Polls the study until it is in `state` (30 s at most).
async fn wait_for(c: &Client, url: &str, id: &str, state: &str) -> Value {
    for _ in 0..300 {
        let v = get(c, url, &format!("/v1/studies/{id}")).await;
        if v["state"] == state {
            return v;
        }
        assert!(
            !["succeeded", "failed", "cancelled"].contains(&v["state"].as_str().unwrap())
                || v["state"] == state,
            "study ended {} instead of {state}: {}",
            v["state"],
            v["error"]
        );
        tokio::time::sleep(Duration::from_millis(100)).await;
    }
    panic!("study {id} never reached {state}");
}

/// Reads a study's SSE stream to its end: (id, event, data).
async fn read_sse(c: &Client, url: &str, id: &str) -> Vec<(i64, String, Value)> {
    let text = tokio::time::timeout(Duration::from_secs(20), async {
        let r = c
            .get(format!("{url}/v1/studies/{id}/events"))
            .send()
            .await
            .unwrap();
        r.text().await.unwrap()
    })
    .await
    .expect("the stream ends after the terminal state");
    text.split("\n\n")
        .filter_map(|block| {
            let (mut i, mut e, mut d) = (None, None, None);
            for line in block.lines() {
                if let Some(v) = line.strip_prefix("id:") {
                    i = v.trim().parse().ok();
                } else if let Some(v) = line.strip_prefix("event:") {
                    e = Some(v.trim().to_string());
                } else if let Some(v) = line.strip_prefix("data:") {
                    d = serde_json::from_str(v.trim()).ok();
                }
            }
            Some((i?, e?, d?))
        })
        .collect()
}

async fn counts(c: &Client, url: &str) -> (usize, usize) {
    let s = get(c, url, "/v1/studies").await["studies"]
        .as_array()
        .unwrap()
        .len();
    let j = get(c, url, "/v1/jobs").await["jobs"]
        .as_array()
        .unwrap()
        .len();
    (s, j)
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn bad_inputs_name_their_field_and_create_nothing() {
    let dir = tempfile::tempdir().unwrap();
    let s = start(dir.path()).await;
    let (c, url) = (Client::new(), s.url());
    let model = cube_id(&c, &url).await;

    let mut sum = study_body(&model);
    sum["climate"]["sectors"][3]["frequency"] = json!(0.2);
    let mut k = study_body(&model);
    k["climate"]["sectors"][1]["weibull_k"] = json!(0.0);
    let mut crit = study_body(&model);
    crit["criteria"] = json!("beaufort");
    let mut dup = study_body(&model);
    dup.as_object_mut().unwrap().remove("sectors");
    dup["directions_deg"] = json!([0.0, 90.0, 0.0, 270.0]);
    let mut wide = study_body(&model);
    wide["sectors"] = json!(37);
    let mut dur = study_body(&model);
    dur["scenario"]["duration_s"] = json!(0.0);
    let mut height = study_body(&model);
    height["scenario"]["wind"]["reference_height_m"] = json!(30.0);
    let mut no_model = study_body(&model);
    no_model["model_id"] = json!(uuid::Uuid::now_v7().to_string());
    let mut mismatch = study_body(&model);
    mismatch["sectors"] = json!(8);
    let cases: Vec<(&str, Value, &str)> = vec![
        ("frequencies summing to 0.85", sum, "climate"),
        ("a Weibull k of 0", k, "climate.sectors[1].weibull_k"),
        ("unknown criteria", crit, "criteria"),
        ("a duplicated direction", dup, "directions_deg[2]"),
        ("37 sectors", wide, "sectors"),
        ("a zero duration", dur, "scenario.duration_s"),
        (
            "another reference height",
            height,
            "scenario.wind.reference_height_m",
        ),
        ("an unknown model", no_model, "model_id"),
        ("8 directions for 4 sectors", mismatch, "climate.sectors"),
    ];
    for (what, body, field) in cases {
        let (st, e) = post(&c, &url, "/v1/studies", &body).await;
        assert_eq!(st, StatusCode::UNPROCESSABLE_ENTITY, "{what}: {e}");
        let named = e["error"]["details"]["field"].as_str().unwrap_or("");
        assert!(
            named.starts_with(field),
            "{what}: named {named:?}, want {field:?}: {e}"
        );
    }
    // An EPW upload that is not one names its line.
    let r = c
        .post(format!("{url}/v1/climates?format=epw"))
        .body("this,is\nnot,an,epw\n")
        .send()
        .await
        .unwrap();
    assert_eq!(r.status(), StatusCode::UNPROCESSABLE_ENTITY);
    let e: Value = r.json().await.unwrap();
    let at = e["error"]["details"]["field"].as_str().unwrap();
    assert!(at.starts_with("line "), "{e}");
    // A study naming a climate that was never fitted.
    let mut named = study_body(&model);
    named["climate"] = json!({"hourly_csv": uuid::Uuid::now_v7().to_string()});
    let (st, e) = post(&c, &url, "/v1/studies", &named).await;
    assert_eq!(st, StatusCode::UNPROCESSABLE_ENTITY);
    assert_eq!(e["error"]["details"]["field"], "climate.hourly_csv");

    assert_eq!(counts(&c, &url).await, (0, 0), "nothing was created");
    s.shutdown().await.unwrap();
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_study_fans_out_follows_its_jobs_and_aggregates() {
    let dir = tempfile::tempdir().unwrap();
    let s = start(dir.path()).await;
    let (c, url) = (Client::new(), s.url());
    let model = cube_id(&c, &url).await;
    let (st, study) = post(&c, &url, "/v1/studies", &study_body(&model)).await;
    assert_eq!(st, StatusCode::CREATED, "{study}");
    let id = study["id"].as_str().unwrap().to_string();
    assert_eq!(study["state"], "queued");
    assert_eq!(study["directions_deg"], json!([0.0, 90.0, 180.0, 270.0]));
    assert_eq!(study["progress"]["jobs_total"], 4);

    let jobs = get(&c, &url, &format!("/v1/jobs?study_id={id}")).await;
    let jobs = jobs["jobs"].as_array().unwrap();
    assert_eq!(jobs.len(), 4);
    let mut dirs: Vec<f64> = jobs
        .iter()
        .map(|j| {
            assert_eq!(j["study_id"], id.as_str());
            assert_eq!(j["scenario"]["wind"]["reference_height_m"], 10.0);
            j["scenario"]["wind"]["direction_deg"].as_f64().unwrap()
        })
        .collect();
    dirs.sort_by(f64::total_cmp);
    assert_eq!(dirs, [0.0, 90.0, 180.0, 270.0]);
    assert_eq!(
        counts(&c, &url).await,
        (1, 4),
        "the study's jobs are ordinary jobs"
    );

    run_one(&c, &url).await;
    let half = wait_for(&c, &url, &id, "running").await;
    assert_eq!(half["progress"]["jobs_succeeded"], 1);
    assert!((half["progress"]["fraction"].as_f64().unwrap() - 0.25).abs() < 1e-9);
    for _ in 0..3 {
        run_one(&c, &url).await;
    }
    let done = wait_for(&c, &url, &id, "succeeded").await;
    assert_eq!(done["progress"]["fraction"], 1.0);
    assert!(done["report"].is_object(), "{done}");

    let arts = get(&c, &url, &format!("/v1/studies/{id}/artifacts")).await;
    let names: Vec<&str> = arts
        .as_array()
        .unwrap()
        .iter()
        .map(|a| a["name"].as_str().unwrap())
        .collect();
    assert_eq!(names, ARTIFACTS);
    let report: Value = c
        .get(format!("{url}/v1/studies/{id}/artifacts/report.json"))
        .send()
        .await
        .unwrap()
        .json()
        .await
        .unwrap();
    assert_eq!(report, done["report"]);
    let png = c
        .get(format!("{url}/v1/studies/{id}/artifacts/comfort.png"))
        .header("range", "bytes=0-7")
        .send()
        .await
        .unwrap();
    assert_eq!(png.status(), StatusCode::PARTIAL_CONTENT);
    assert_eq!(png.bytes().await.unwrap().as_ref(), b"\x89PNG\r\n\x1a\n");

    let events = read_sse(&c, &url, &id).await;
    let states: Vec<&str> = events
        .iter()
        .filter(|e| e.1 == "state")
        .map(|e| e.2["state"].as_str().unwrap())
        .collect();
    assert_eq!(states, ["queued", "running", "aggregating", "succeeded"]);
    assert!(
        events
            .iter()
            .any(|e| e.1 == "progress" && e.2["fraction"] == 1.0)
    );
    assert_eq!(
        events.iter().filter(|e| e.1 == "artifact").count(),
        ARTIFACTS.len()
    );
    assert!(events.windows(2).all(|w| w[0].0 < w[1].0), "ids increase");
    s.shutdown().await.unwrap();
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_failed_direction_fails_the_study_and_cancels_the_others() {
    let dir = tempfile::tempdir().unwrap();
    let s = start(dir.path()).await;
    let (c, url) = (Client::new(), s.url());
    let model = cube_id(&c, &url).await;
    let (_, study) = post(&c, &url, "/v1/studies", &study_body(&model)).await;
    let id = study["id"].as_str().unwrap().to_string();
    let (job, token) = claim(&c, &url).await;
    let jid = job["id"].as_str().unwrap();
    let (st, failed) = worker(
        &c,
        &url,
        &format!("/v1/worker/jobs/{jid}/fail"),
        json!({"lease_token": token, "error": "solver diverged at step 17", "retryable": false}),
    )
    .await;
    assert_eq!(st, StatusCode::OK);
    assert_eq!(failed["state"], "failed");
    let end = wait_for(&c, &url, &id, "failed").await;
    let err = end["error"].as_str().unwrap();
    assert!(
        err.contains("solver diverged at step 17") && err.contains(jid),
        "{err}"
    );
    let states: Vec<&str> = end["jobs"]
        .as_array()
        .unwrap()
        .iter()
        .map(|j| j["state"].as_str().unwrap())
        .collect();
    assert_eq!(states.iter().filter(|s| **s == "failed").count(), 1);
    assert_eq!(
        states.iter().filter(|s| **s == "cancelled").count(),
        3,
        "{states:?}"
    );
    let events = read_sse(&c, &url, &id).await;
    assert_eq!(events.last().unwrap().2["state"], "failed");
    s.shutdown().await.unwrap();
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn cancel_cancels_every_job_of_the_study() {
    let dir = tempfile::tempdir().unwrap();
    let s = start(dir.path()).await;
    let (c, url) = (Client::new(), s.url());
    let model = cube_id(&c, &url).await;
    let (_, study) = post(&c, &url, "/v1/studies", &study_body(&model)).await;
    let id = study["id"].as_str().unwrap().to_string();
    let (job, token) = claim(&c, &url).await;
    let jid = job["id"].as_str().unwrap().to_string();
    let (st, v) = post(&c, &url, &format!("/v1/studies/{id}/cancel"), &json!({})).await;
    assert_eq!(st, StatusCode::ACCEPTED);
    assert_eq!(v["state"], "cancelled");
    for j in v["jobs"].as_array().unwrap() {
        if j["job_id"] == jid.as_str() {
            assert_eq!(
                j["state"], "running",
                "a running job stops at its heartbeat"
            );
        } else {
            assert_eq!(j["state"], "cancelled");
        }
    }
    let (st, hb) = worker(
        &c,
        &url,
        &format!("/v1/worker/jobs/{jid}/heartbeat"),
        json!({"lease_token": token}),
    )
    .await;
    assert_eq!(st, StatusCode::OK);
    assert_eq!(hb["cancel_requested"], true);
    let after = get(&c, &url, &format!("/v1/studies/{id}")).await;
    assert_eq!(after["state"], "cancelled");
    assert_eq!(after["progress"]["jobs_cancelled"], 4);
    // Cancelling again is fine; nothing is left to claim.
    let (st, _) = post(&c, &url, &format!("/v1/studies/{id}/cancel"), &json!({})).await;
    assert_eq!(st, StatusCode::ACCEPTED);
    let (st, _) = worker(
        &c,
        &url,
        "/v1/worker/claim?wait_s=0",
        json!({"worker_id": "w", "backends": ["cpu"]}),
    )
    .await;
    assert_eq!(st, StatusCode::NO_CONTENT);
    s.shutdown().await.unwrap();
}

/// Runs `sql` on the server's database in `dir` (the server is stopped).
async fn on_database(dir: &std::path::Path, sql: &str) {
    let url = support::db::database_url_for(dir).await;
    let db = aerosph_server::db::open(url.as_deref(), dir).await.unwrap();
    match &db {
        Db::Sqlite(p) => sqlx::raw_sql(sqlx::AssertSqlSafe(sql.to_string()))
            .execute(p)
            .await
            .map(|_| ()),
        Db::Postgres(p) => sqlx::raw_sql(sqlx::AssertSqlSafe(sql.to_string()))
            .execute(p)
            .await
            .map(|_| ()),
    }
    .unwrap();
    db.close().await;
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn an_aggregation_a_crash_left_behind_is_taken_up_again() {
    let dir = tempfile::tempdir().unwrap();
    let s = start(dir.path()).await;
    let (c, url) = (Client::new(), s.url());
    let model = cube_id(&c, &url).await;
    let (_, study) = post(&c, &url, "/v1/studies", &study_body(&model)).await;
    let id = study["id"].as_str().unwrap().to_string();
    for _ in 0..4 {
        run_one(&c, &url).await;
    }
    let first = wait_for(&c, &url, &id, "succeeded").await;
    s.shutdown().await.unwrap();

    // As if the server had died mid-aggregation: the study still
    // `aggregating` under a lease that lapsed, no outputs recorded.
    on_database(
        dir.path(),
        &format!(
            "DELETE FROM study_artifacts WHERE study_id = '{id}'; \
             UPDATE studies SET state = 'aggregating', finished_at = NULL, report = NULL, \
             aggregation_token = 'dead-server', aggregation_expires_at = 1 WHERE id = '{id}';"
        ),
    )
    .await;
    let s = start(dir.path()).await;
    let url = s.url();
    let stuck = get(&c, &url, &format!("/v1/studies/{id}")).await;
    assert!(["aggregating", "succeeded"].contains(&stuck["state"].as_str().unwrap()));
    let again = wait_for(&c, &url, &id, "succeeded").await;
    assert_eq!(
        again["report"], first["report"],
        "the same inputs give the same report"
    );
    let arts = get(&c, &url, &format!("/v1/studies/{id}/artifacts")).await;
    assert_eq!(arts.as_array().unwrap().len(), ARTIFACTS.len());
    s.shutdown().await.unwrap();
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_climate_fitted_from_hourly_records_drives_a_study() {
    let dir = tempfile::tempdir().unwrap();
    let s = start(dir.path()).await;
    let (c, url) = (Client::new(), s.url());
    let model = cube_id(&c, &url).await;
    // A year of hourly records, 40 % from the west, the rest spread.
    let mut csv = String::from("direction_deg,speed_m_s\n");
    for h in 0..8760u32 {
        let dir = match h % 10 {
            0..=3 => 270.0,
            4..=5 => 0.0,
            6..=7 => 90.0,
            _ => 180.0,
        };
        let speed = 1.0 + f64::from((h * 7919) % 97) / 10.0;
        csv.push_str(&format!("{dir},{speed}\n"));
    }
    let r = c
        .post(format!("{url}/v1/climates?sectors=4&reference_height_m=10"))
        .body(csv.clone())
        .send()
        .await
        .unwrap();
    assert_eq!(r.status(), StatusCode::CREATED);
    let fit: Value = r.json().await.unwrap();
    assert_eq!(fit["source"], "csv");
    assert_eq!(fit["records"], 8760);
    let sectors = fit["climate"]["sectors"].as_array().unwrap();
    assert_eq!(sectors.len(), 4);
    let west = sectors
        .iter()
        .find(|s| s["direction_deg"] == 270.0)
        .unwrap();
    assert!(
        (west["frequency"].as_f64().unwrap() - 0.4).abs() < 0.01,
        "{fit}"
    );
    // A CSV without its height is refused, naming the parameter.
    let r = c
        .post(format!("{url}/v1/climates?sectors=4"))
        .body(csv)
        .send()
        .await
        .unwrap();
    assert_eq!(r.status(), StatusCode::UNPROCESSABLE_ENTITY);

    let mut body = study_body(&model);
    body["climate"] = json!({"hourly_csv": fit["id"]});
    let (st, study) = post(&c, &url, "/v1/studies", &body).await;
    assert_eq!(st, StatusCode::CREATED, "{study}");
    assert_eq!(study["climate"], fit["climate"]);
    s.shutdown().await.unwrap();
}
