//! Device comparisons over real HTTP: a scenario with devices and tracers
//! becomes two ordinary jobs (as submitted, and with `devices: []`); acting
//! as the worker, the test completes both with known summaries and reads
//! the answer lines and numbers built from them. A scenario without
//! devices, tracers or zones is 422 naming the field and creates no job;
//! cancelling ends both jobs. With `AEROSPH_TEST_DATABASE_URL` set each
//! test runs on its own Postgres database.

mod support;

use reqwest::{Client, StatusCode};
use serde_json::{Value, json};
use support::{claim, job, upload_cube, worker_post};

/// Wind from the west around the cube [0, 10 m]³: a release upwind, a zone
/// in the lee and the model's inside, an aspirator and a fan downwind.
fn scenario(model: &Value) -> Value {
    json!({
        "model_id": model["id"], "name": "cube, lee aspirator",
        "wind": {"speed_m_s": 10.0, "direction_deg": 270.0},
        "resolution": {"target_particles": 20000}, "duration_s": 1.0,
        "devices": [
            {"name": "asp_1", "kind": "aspirator",
             "box_m": {"min": [20, 0, 1], "max": [24, 4, 3]}, "flow_m3_s": 5.0},
            {"name": "fan_1", "kind": "fan",
             "box_m": {"min": [20, 6, 1], "max": [24, 9, 3]}, "velocity_m_s": [0, -4, 0]}
        ],
        "tracers": {
            "releases": [{"name": "midges", "box_m": {"min": [-20, 0, 1], "max": [-15, 10, 5]},
                          "count": 1000, "start_s": 0.0, "end_s": 0.5}],
            "zones": [{"name": "lee", "box_m": {"min": [10, 0, 0], "max": [20, 10, 10]}},
                      {"name": "inside", "inside_model": true}]
        }
    })
}

fn row(zone: &str, entered: u64) -> Value {
    json!({"release": "midges", "zone": zone, "entered": entered,
           "fraction_entered": entered as f64 / 1000.0, "first_arrival_s": 0.4,
           "mean_residence_s": 0.2, "deposited": 3, "left": 100})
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

async fn get(c: &Client, url: &str, path: &str) -> (StatusCode, Value) {
    let r = c.get(format!("{url}{path}")).send().await.unwrap();
    let s = r.status();
    (s, r.json().await.unwrap_or(Value::Null))
}

async fn job_count(c: &Client, url: &str) -> usize {
    let (_, list) = get(c, url, "/v1/jobs").await;
    list["jobs"].as_array().unwrap().len()
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_scenario_without_devices_tracers_or_zones_is_refused_by_field() {
    let dir = tempfile::tempdir().unwrap();
    let server = support::start(dir.path(), |_| {}).await;
    let (c, url) = (Client::new(), server.url());
    let model = upload_cube(&c, &url, 10.0).await;
    let good = scenario(&model);
    let without = |key: &str| {
        let mut s = good.clone();
        match key {
            "devices" => s["devices"] = json!([]),
            "tracers" => {
                s.as_object_mut().unwrap().remove("tracers");
            }
            _ => s["tracers"]["zones"] = json!([]),
        }
        s
    };
    let mut bad_speed = good.clone();
    bad_speed["wind"]["speed_m_s"] = json!(-1.0);
    let mut bad_device = good.clone();
    bad_device["devices"][0]["box_m"] = json!({"min": [8, 2, 2], "max": [12, 4, 4]});
    let cases = [
        (without("devices"), "devices"),
        (without("tracers"), "tracers"),
        (without("zones"), "tracers.zones"),
        (bad_speed, "wind.speed_m_s"),
        // Over the cube's east face: the job with devices is refused.
        (bad_device, "devices[0].box_m"),
    ];
    for (body, field) in cases {
        let (s, e) = post(&c, &url, "/v1/comparisons", &body).await;
        assert_eq!(s, StatusCode::UNPROCESSABLE_ENTITY, "{field}: {e}");
        assert_eq!(e["error"]["details"]["field"], field, "{e}");
    }
    assert_eq!(
        job_count(&c, &url).await,
        0,
        "a refused comparison made jobs"
    );
    let (s, _) = get(&c, &url, "/v1/comparisons/not-a-uuid").await;
    assert_eq!(s, StatusCode::NOT_FOUND);
    let (s, _) = get(&c, &url, &format!("/v1/comparisons/{}", uuid::Uuid::nil())).await;
    assert_eq!(s, StatusCode::NOT_FOUND);
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn both_jobs_succeeded_give_the_answer_from_their_summaries() {
    let dir = tempfile::tempdir().unwrap();
    let server = support::start(dir.path(), |_| {}).await;
    let (c, url) = (Client::new(), server.url());
    let model = upload_cube(&c, &url, 10.0).await;
    let r = c
        .post(format!("{url}/v1/comparisons"))
        .json(&scenario(&model))
        .send()
        .await
        .unwrap();
    assert_eq!(r.status(), StatusCode::CREATED);
    let location = r.headers()["location"].to_str().unwrap().to_string();
    let cmp: Value = r.json().await.unwrap();
    let id = cmp["id"].as_str().unwrap().to_string();
    assert_eq!(location, format!("/v1/comparisons/{id}"));
    assert_eq!(cmp["state"], "queued");
    assert_eq!(cmp["answer"], json!([]));
    let with_id = cmp["with_devices"]["job_id"].as_str().unwrap().to_string();
    let without_id = cmp["without_devices"]["job_id"]
        .as_str()
        .unwrap()
        .to_string();

    // Two ordinary jobs: the scenario as submitted, and without its devices.
    let with = job(&c, &url, &with_id).await;
    let without = job(&c, &url, &without_id).await;
    assert_eq!(with["scenario"]["devices"].as_array().unwrap().len(), 2);
    // An empty device list is left out of the stored scenario.
    let none = &without["scenario"]["devices"];
    assert!(none.is_null() || none == &json!([]), "{none}");
    assert_eq!(without["scenario"]["tracers"], with["scenario"]["tracers"]);
    assert_eq!(
        without["scenario"]["name"],
        "cube, lee aspirator (without devices)"
    );
    assert_eq!(job_count(&c, &url).await, 2);

    // As the worker: claim both, complete them with known summaries.
    let summaries = [
        (
            with_id.clone(),
            json!({"tracers": [row("lee", 120), row("inside", 0)],
                   "devices": [
                       {"name": "asp_1", "kind": "aspirator", "set_flow_m3_s": 5.0,
                        "achieved_flow_m3_s": 4.871, "set_velocity_m_s": null,
                        "achieved_mean_velocity_m_s": null},
                       {"name": "fan_1", "kind": "fan", "set_flow_m3_s": 32.0,
                        "achieved_flow_m3_s": null, "set_velocity_m_s": [0, -4, 0],
                        "achieved_mean_velocity_m_s": null}]}),
        ),
        (
            without_id.clone(),
            json!({"tracers": [row("inside", 0), row("lee", 310)]}),
        ),
    ];
    let mut leases = std::collections::HashMap::new();
    for _ in 0..2 {
        let (s, cl) = claim(&c, &url, "test/w").await;
        assert_eq!(s, StatusCode::OK);
        let jid = cl["job"]["id"].as_str().unwrap().to_string();
        leases.insert(jid, cl["lease_token"].as_str().unwrap().to_string());
    }
    let (_, running) = get(&c, &url, &format!("/v1/comparisons/{id}")).await;
    assert_eq!(running["state"], "running");
    for (k, (jid, summary)) in summaries.iter().enumerate() {
        let body = json!({"lease_token": leases[jid], "summary": summary});
        let (s, e) = worker_post(&c, &url, &format!("/v1/worker/jobs/{jid}/complete"), body).await;
        assert_eq!(s, StatusCode::OK, "{e}");
        let (_, now) = get(&c, &url, &format!("/v1/comparisons/{id}")).await;
        if k == 0 {
            // One job done: no answer yet.
            assert_eq!(now["state"], "running");
            assert_eq!(now["with_devices"]["state"], "succeeded");
            assert_eq!(now["answer"], json!([]));
        }
    }
    let (s, done) = get(&c, &url, &format!("/v1/comparisons/{id}")).await;
    assert_eq!(s, StatusCode::OK);
    assert_eq!(done["state"], "succeeded", "{done}");
    assert_eq!(
        done["answer"],
        json!([
            "fraction of midges entering lee: 0.31 without devices, 0.12 with",
            "fraction of midges entering inside: 0.00 without devices, 0.00 with",
            "asp_1 (aspirator): 4.87 m³/s achieved of 5.00 m³/s set",
            "fan_1 (fan): 32.00 m³/s set, achieved not measured",
        ])
    );
    let lee = &done["rows"][0];
    assert_eq!(lee["zone"], "lee");
    assert_eq!(lee["without_devices"]["entered"], 310);
    assert_eq!(lee["with_devices"]["entered"], 120);
    assert!((lee["fraction_change"].as_f64().unwrap() + 0.19).abs() < 1e-12);
    assert_eq!(done["devices"][0]["achieved_flow_m3_s"], 4.871);
    assert_eq!(done["warnings"], json!([]));

    let (s, list) = get(&c, &url, "/v1/comparisons").await;
    assert_eq!(s, StatusCode::OK);
    assert_eq!(list["comparisons"][0]["id"], id.as_str());
    assert_eq!(list["comparisons"][0]["answer"], done["answer"]);
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn cancelling_a_comparison_cancels_both_jobs() {
    let dir = tempfile::tempdir().unwrap();
    let server = support::start(dir.path(), |_| {}).await;
    let (c, url) = (Client::new(), server.url());
    let model = upload_cube(&c, &url, 10.0).await;
    let (s, cmp) = post(&c, &url, "/v1/comparisons", &scenario(&model)).await;
    assert_eq!(s, StatusCode::CREATED, "{cmp}");
    let id = cmp["id"].as_str().unwrap();
    let (s, cl) = claim(&c, &url, "test/w").await;
    assert_eq!(s, StatusCode::OK);
    let (s, after) = post(
        &c,
        &url,
        &format!("/v1/comparisons/{id}/cancel"),
        &json!({}),
    )
    .await;
    assert_eq!(s, StatusCode::ACCEPTED, "{after}");
    // The queued job ends at once; the claimed one at its next heartbeat.
    let claimed = cl["job"]["id"].as_str().unwrap();
    let other = [&after["with_devices"], &after["without_devices"]]
        .into_iter()
        .find(|j| j["job_id"] != claimed)
        .unwrap();
    assert_eq!(other["state"], "cancelled");
    assert_eq!(after["state"], "cancelled");
    assert_eq!(job(&c, &url, claimed).await["cancel_requested"], true);
}
