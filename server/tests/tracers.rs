//! The scenario's `tracers` at submit, over real HTTP: a good one is
//! accepted; a release box outside the domain or inside the model, more
//! than 10 M tracers, a zone with no fluid and the request-only errors
//! answer 422 naming the field, and create no job. A job's
//! `tracers/zones.json` (the zone series the dashboard charts) is stored
//! and served as JSON, byte for byte.

mod support;

use aerosph_server::Server;
use reqwest::{Client, StatusCode};
use serde_json::{Value, json};

async fn start(dir: &std::path::Path) -> Server {
    support::start(dir, |_| {}).await
}

fn release(min: [f64; 3], max: [f64; 3], count: u64) -> Value {
    json!({"name": "r", "box_m": {"min": min, "max": max}, "count": count,
           "start_s": 0.0, "end_s": 0.5})
}

fn scenario(model: &str, tracers: Value) -> Value {
    json!({"model_id": model, "wind": {"speed_m_s": 10.0, "direction_deg": 270.0},
           "resolution": {"target_particles": 20000}, "duration_s": 1.0, "tracers": tracers})
}

#[tokio::test]
async fn tracers_are_checked_against_the_domain_and_the_model() {
    let dir = tempfile::tempdir().unwrap();
    let server = start(dir.path()).await;
    let url = format!("http://{}", server.addr());
    let c = Client::new();
    let r = c
        .post(format!("{url}/v1/models?name=cube"))
        .header("content-type", "application/octet-stream")
        .body(support::cube_stl())
        .send()
        .await
        .unwrap();
    assert_eq!(r.status(), StatusCode::CREATED);
    let model: Value = r.json().await.unwrap();
    let model = model["id"].as_str().unwrap().to_string();

    // Upwind of the cube (wind from the west blows +x), zones around it.
    let good = json!({
        "releases": [release([-20.0, 0.0, 1.0], [-15.0, 10.0, 5.0], 1000)],
        "zones": [{"name": "lee", "box_m": {"min": [10.0, 0.0, 0.0], "max": [20.0, 10.0, 10.0]}},
                  {"name": "inside", "inside_model": true}]
    });
    let r = c
        .post(format!("{url}/v1/jobs"))
        .json(&scenario(&model, good.clone()))
        .send()
        .await
        .unwrap();
    assert_eq!(
        r.status(),
        StatusCode::CREATED,
        "{}",
        r.text().await.unwrap()
    );

    let zone = |min: [f64; 3], max: [f64; 3]| {
        let mut t = good.clone();
        t["zones"][0]["box_m"] = json!({"min": min, "max": max});
        t
    };
    let releases = |rs: Vec<Value>| {
        let mut t = good.clone();
        t["releases"] = json!(rs);
        t
    };
    let bad = [
        // Outside the domain (it reaches 5 H = 50 m upwind).
        (
            releases(vec![release([-400.0, 0.0, 1.0], [-390.0, 5.0, 5.0], 10)]),
            "tracers.releases[0].box_m",
        ),
        // Wholly inside the cube.
        (
            releases(vec![release([2.0, 2.0, 2.0], [8.0, 8.0, 8.0], 10)]),
            "tracers.releases[0].box_m",
        ),
        (
            releases(vec![release(
                [-20.0, 0.0, 1.0],
                [-15.0, 1.0, 2.0],
                20_000_000,
            )]),
            "tracers.releases[0].count",
        ),
        (
            releases(vec![
                release([-20.0, 0.0, 1.0], [-15.0, 1.0, 2.0], 6_000_000),
                {
                    let mut r = release([-20.0, 2.0, 1.0], [-15.0, 3.0, 2.0], 6_000_000);
                    r["name"] = json!("s");
                    r
                },
            ]),
            "tracers.releases",
        ),
        (
            zone([3.0, 3.0, 3.0], [7.0, 7.0, 7.0]),
            "tracers.zones[0].box_m",
        ),
        (
            zone([500.0, 0.0, 0.0], [510.0, 5.0, 5.0]),
            "tracers.zones[0].box_m",
        ),
        (
            {
                let mut t = good.clone();
                t["releases"][0]["settling_speed_m_s"] = json!(-0.1);
                t
            },
            "tracers.releases[0].settling_speed_m_s",
        ),
    ];
    for (tracers, field) in bad {
        for route in ["/v1/jobs", "/v1/jobs/estimate"] {
            let r = c
                .post(format!("{url}{route}"))
                .json(&scenario(&model, tracers.clone()))
                .send()
                .await
                .unwrap();
            assert_eq!(
                r.status(),
                StatusCode::UNPROCESSABLE_ENTITY,
                "{route} {field}"
            );
            let e: Value = r.json().await.unwrap();
            assert_eq!(e["error"]["details"]["field"], field, "{route}: {e}");
        }
    }
    let jobs: Value = c
        .get(format!("{url}/v1/jobs"))
        .send()
        .await
        .unwrap()
        .json()
        .await
        .unwrap();
    assert_eq!(jobs["jobs"].as_array().map(Vec::len), Some(1), "{jobs}");
}

#[tokio::test]
async fn the_zone_series_artifact_is_served_as_json_for_the_dashboard() {
    let dir = tempfile::tempdir().unwrap();
    let server = support::start(dir.path(), |_| {}).await;
    let (c, url) = (Client::new(), server.url());
    let (_, id, token) = support::running_job(&c, &url).await;
    let series = json!({"releases": ["midges"], "zones": ["lee", "inside"], "records": [
        {"sim_time_s": 0.5, "zones": [{"zone": "lee", "count": 3, "by_release": [3]},
                                      {"zone": "inside", "count": 0, "by_release": [0]}]}]});
    let bytes = serde_json::to_vec(&series).unwrap();
    let name = "tracers/zones.json";
    let (s, body) = support::put_artifact(&c, &url, &id, &token, name, bytes.clone()).await;
    assert_eq!(s, StatusCode::CREATED, "{body}");
    let listed = support::list_artifacts(&c, &url, &id).await;
    let row = listed.iter().find(|a| a["name"] == name).expect("listed");
    assert_eq!(row["content_type"], "application/json");
    assert_eq!(row["bytes"], bytes.len());
    let (s, got) = support::get_artifact(&c, &url, &id, name, None).await;
    assert_eq!(s, StatusCode::OK);
    assert_eq!(got, bytes);
    // The dashboard asks for this very name.
    let app = c.get(format!("{url}/assets/app.js")).send().await.unwrap();
    assert!(app.text().await.unwrap().contains("'tracers/zones.json'"));
}
