//! Variable resolution at submit, over real HTTP: levels outside 1–5, a
//! refine margin that does not fit the domain or comes without levels, a
//! level whose spacing exceeds the domain are 422 naming the field; a
//! good multi-level scenario is 422 `resolution.levels` too, with the plan
//! it would run on, as the multi-level solver is not built yet (a job must
//! not silently run uniform). No job is created by any of them.

mod support;

use reqwest::{Client, StatusCode};
use serde_json::{Value, json};

async fn submit(c: &Client, url: &str, model: &str, resolution: Value) -> (StatusCode, Value) {
    let body = json!({"model_id": model, "wind": {"speed_m_s": 10.0, "direction_deg": 270.0},
                      "resolution": resolution, "duration_s": 1.0});
    support::post_job(c, url, &body).await
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn levels_are_checked_and_refused_until_the_solver_exists() {
    let dir = tempfile::tempdir().unwrap_or_else(|e| panic!("{e}"));
    let s = support::start(dir.path(), |_| {}).await;
    let (c, url) = (Client::new(), s.url());
    let model = support::upload_cube(&c, &url, 10.0).await;
    let model = model["id"].as_str().unwrap_or_default().to_string();
    // The cube's domain: 50 m upstream and to the sides, 60 m high.
    for (resolution, field, says) in [
        (
            json!({"particle_spacing_m": 1.0, "levels": 0}),
            "resolution.levels",
            "between 1 and 5",
        ),
        (
            json!({"particle_spacing_m": 1.0, "levels": 6}),
            "resolution.levels",
            "between 1 and 5",
        ),
        (
            json!({"particle_spacing_m": 1.0, "refine_margin_m": 5.0}),
            "resolution.refine_margin_m",
            "levels > 1",
        ),
        (
            json!({"particle_spacing_m": 1.0, "levels": 3, "refine_margin_m": 60.0}),
            "resolution.refine_margin_m",
            "does not fit the domain",
        ),
        (
            json!({"particle_spacing_m": 8.0, "levels": 5}),
            "resolution.levels",
            "exceeds the domain",
        ),
        (
            json!({"particle_spacing_m": 1.0, "levels": 3}),
            "resolution.levels",
            "not built yet",
        ),
    ] {
        let (status, body) = submit(&c, &url, &model, resolution.clone()).await;
        assert_eq!(
            status,
            StatusCode::UNPROCESSABLE_ENTITY,
            "{resolution}: {body}"
        );
        assert_eq!(
            body["error"]["details"]["field"], field,
            "{resolution}: {body}"
        );
        let message = body["error"]["message"].as_str().unwrap_or_default();
        assert!(message.contains(says), "{resolution}: {body}");
    }
    let jobs: Value = c
        .get(format!("{url}/v1/jobs"))
        .send()
        .await
        .unwrap_or_else(|e| panic!("{e}"))
        .json()
        .await
        .unwrap_or_else(|e| panic!("{e}"));
    assert_eq!(jobs["jobs"].as_array().map(Vec::len), Some(0), "{jobs}");
    // One level is the uniform run it always was.
    let (status, job) = submit(
        &c,
        &url,
        &model,
        json!({"target_particles": 100000, "levels": 1}),
    )
    .await;
    assert_eq!(status, StatusCode::CREATED, "{job}");
    s.shutdown().await.unwrap_or_else(|e| panic!("{e}"));
}
