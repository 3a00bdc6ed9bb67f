//! Ventilation devices at submit, over real HTTP: a device box that
//! overlaps the model or reaches outside the domain, and a bad device
//! field, are 422 naming the field; good devices are stored with the job.

mod support;

use aerosph_server::Server;
use reqwest::{Client, StatusCode};
use serde_json::{Value, json};

async fn start(dir: &std::path::Path) -> Server {
    support::start(dir, |_| {}).await
}

fn fan(min: [f64; 3], max: [f64; 3]) -> Value {
    json!({"name": "fan_1", "kind": "fan", "box_m": {"min": min, "max": max}, "velocity_m_s": [0, -4, 0]})
}

fn aspirator(flow: f64) -> Value {
    json!({"name": "asp_1", "kind": "aspirator",
           "box_m": {"min": [20, 0, 1], "max": [24, 4, 3]}, "flow_m3_s": flow})
}

async fn submit(c: &Client, url: &str, model: &str, devices: Value) -> (StatusCode, Value) {
    // Wind from the west: the wind frame is the model frame.
    let body = json!({"model_id": model, "wind": {"speed_m_s": 10.0, "direction_deg": 270.0},
                      "resolution": {"target_particles": 200000},
                      "duration_s": 1.0, "devices": devices});
    support::post_job(c, url, &body).await
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn device_boxes_are_checked_against_the_model_and_the_domain() {
    let dir = tempfile::tempdir().unwrap_or_else(|e| panic!("{e}"));
    let s = start(dir.path()).await;
    let (c, url) = (Client::new(), s.url());
    let r = c
        .post(format!("{url}/v1/models?name=cube"))
        .header("content-type", "application/octet-stream")
        .body(support::cube_stl())
        .send()
        .await
        .unwrap_or_else(|e| panic!("{e}"));
    assert_eq!(r.status(), StatusCode::CREATED);
    let model: Value = r.json().await.unwrap_or_else(|e| panic!("{e}"));
    let model = model["id"].as_str().unwrap_or_default().to_string();

    let refused = |(status, body): (StatusCode, Value), field: &str| {
        assert_eq!(status, StatusCode::UNPROCESSABLE_ENTITY, "{body}");
        assert_eq!(body["error"]["details"]["field"], field, "{body}");
    };
    // Straddling the cube's east face.
    refused(
        submit(
            &c,
            &url,
            &model,
            json!([aspirator(5.0), fan([8.0, 2.0, 2.0], [12.0, 4.0, 4.0])]),
        )
        .await,
        "devices[1].box_m",
    );
    // Inside the solid, touching no face.
    refused(
        submit(
            &c,
            &url,
            &model,
            json!([fan([4.0, 4.0, 4.0], [6.0, 6.0, 6.0])]),
        )
        .await,
        "devices[0].box_m",
    );
    // Upstream of the inflow (the domain starts 5 H = 50 m west of the cube).
    refused(
        submit(
            &c,
            &url,
            &model,
            json!([fan([-100.0, 0.0, 1.0], [-90.0, 2.0, 3.0])]),
        )
        .await,
        "devices[0].box_m",
    );
    // The api's own checks.
    refused(
        submit(
            &c,
            &url,
            &model,
            json!([fan([0.0, 0.0, 12.0], [10.0, 10.0, 14.0]), aspirator(-1.0)]),
        )
        .await,
        "devices[1].flow_m3_s",
    );
    // A fan over the roof and an aspirator beside the cube are accepted and kept.
    let (status, job) = submit(
        &c,
        &url,
        &model,
        json!([fan([0.0, 0.0, 12.0], [10.0, 10.0, 14.0]), aspirator(25.0)]),
    )
    .await;
    assert_eq!(status, StatusCode::CREATED, "{job}");
    assert_eq!(job["scenario"]["devices"][1]["flow_m3_s"], 25.0);
    assert_eq!(job["scenario"]["devices"][0]["kind"], "fan");
    s.shutdown().await.unwrap_or_else(|e| panic!("{e}"));
}
