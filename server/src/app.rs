//! The router: routes grouped by who may call them, with the tower-http
//! layers (tracing, the Host/Origin guard, CORS when origins are
//! configured, compression of JSON, timeouts on ordinary requests and on
//! stalled request bodies, panics and bare statuses turned into JSON
//! errors). It imports the handlers and the state; nothing imports it but
//! `start`.

use std::sync::Arc;
use std::time::{Duration, Instant};

use axum::Router;
use axum::extract::{DefaultBodyLimit, MatchedPath, Request, State};
use axum::http::{HeaderMap, HeaderValue, Method, StatusCode, header};
use axum::middleware::{Next, from_fn_with_state, map_response};
use axum::response::{IntoResponse, Response};
use axum::routing::{get, post, put};
use tower_http::catch_panic::CatchPanicLayer;
use tower_http::compression::CompressionLayer;
use tower_http::cors::{AllowOrigin, Any, CorsLayer};
use tower_http::timeout::{RequestBodyTimeoutLayer, TimeoutLayer};
use tower_http::trace::TraceLayer;

use crate::config::Config;
use crate::error::{ApiError, for_status};
use crate::metrics::UNMATCHED;
use crate::origin_guard::{self, OriginGuard};
use crate::routes::{artifacts, comparisons, jobs, models, ops, studies, worker};
use crate::state::AppState;
use crate::{auth, openapi};

pub fn router(st: AppState) -> Router {
    let timeout =
        TimeoutLayer::with_status_code(StatusCode::REQUEST_TIMEOUT, st.config.request_timeout);

    let client_quick = Router::new()
        .route("/v1/models", get(models::list))
        .route("/v1/models/{id}", get(models::get).delete(models::delete))
        .route("/v1/jobs", post(jobs::submit).get(jobs::list))
        .route("/v1/jobs/estimate", post(jobs::estimate))
        .route("/v1/jobs/{id}", get(jobs::get))
        .route("/v1/jobs/{id}/cancel", post(jobs::cancel))
        .route("/v1/jobs/{id}/artifacts", get(artifacts::list))
        .route("/v1/studies", post(studies::submit).get(studies::list))
        .route("/v1/studies/{id}", get(studies::get))
        .route("/v1/studies/{id}/cancel", post(studies::cancel))
        .route("/v1/studies/{id}/artifacts", get(studies::artifacts))
        .route("/v1/climates/{id}", get(studies::get_climate))
        .route(
            "/v1/comparisons",
            post(comparisons::submit).get(comparisons::list),
        )
        .route("/v1/comparisons/{id}", get(comparisons::get))
        .route("/v1/comparisons/{id}/cancel", post(comparisons::cancel))
        .layer(timeout);
    let client_streaming = Router::new()
        .route(
            "/v1/models",
            post(models::upload).layer(DefaultBodyLimit::disable()),
        )
        .route("/v1/models/{id}/stl", get(models::download))
        .route("/v1/jobs/{id}/events", get(jobs::events))
        .route("/v1/jobs/{id}/artifacts/{*name}", get(artifacts::download))
        .route("/v1/studies/{id}/events", get(studies::events))
        .route("/v1/studies/{id}/artifacts/{*name}", get(studies::download))
        .route(
            "/v1/climates",
            post(studies::fit_climate).layer(DefaultBodyLimit::disable()),
        );
    let client = client_quick
        .merge(client_streaming)
        .route_layer(from_fn_with_state(st.clone(), auth::client));

    let worker_quick = Router::new()
        .route("/v1/worker/jobs/{id}/heartbeat", post(worker::heartbeat))
        .route("/v1/worker/jobs/{id}/complete", post(worker::complete))
        .route("/v1/worker/jobs/{id}/fail", post(worker::fail))
        .route("/v1/worker/jobs/{id}/release", post(worker::release))
        .layer(timeout);
    let worker_streaming = Router::new()
        .route("/v1/worker/claim", post(worker::claim))
        .route(
            "/v1/worker/jobs/{id}/artifacts/{*name}",
            put(artifacts::upload)
                .get(artifacts::worker_download)
                .layer(DefaultBodyLimit::disable()),
        )
        .route("/v1/worker/models/{id}/stl", get(models::worker_download));
    let worker = worker_quick
        .merge(worker_streaming)
        .route_layer(from_fn_with_state(st.clone(), auth::worker));

    let ops = Router::new()
        .route("/healthz", get(ops::healthz))
        .route("/metrics", get(ops::metrics))
        .route("/v1/openapi.json", get(openapi::serve))
        .layer(timeout);

    let api = Router::new()
        .merge(client)
        .merge(worker)
        .merge(ops)
        .route_layer(from_fn_with_state(st.clone(), track_metrics))
        .with_state(st.clone());

    let guard = Arc::new(OriginGuard::new(
        st.config.listen,
        &st.config.allowed_hosts,
        &st.config.cors_origins,
    ));
    let app = api
        .merge(crate::dashboard::router())
        .fallback(unmatched(st.clone()))
        .layer(map_response(json_errors))
        .layer(
            CompressionLayer::new()
                .gzip(true)
                .compress_when(compressible),
        )
        // Per frame, not in total: an upload that keeps sending takes any time.
        .layer(RequestBodyTimeoutLayer::new(st.config.body_idle_timeout))
        .layer(from_fn_with_state(guard, origin_guard::guard));
    // Same origin by default: no CORS headers at all unless origins are configured.
    let app = match cors(&st.config) {
        Some(cors) => app.layer(cors),
        None => app,
    };
    app.layer(TraceLayer::new_for_http())
        .layer(CatchPanicLayer::custom(panic_response))
}

/// The 404 of every path no route matches, counted under one route label.
fn unmatched(
    st: AppState,
) -> impl Fn(Method) -> std::future::Ready<Response> + Clone + Send + Sync + 'static {
    move |method: Method| {
        st.metrics.record(&method, UNMATCHED, 404, 0.0);
        std::future::ready(
            ApiError::new(
                StatusCode::NOT_FOUND,
                aerosph_api::codes::NOT_FOUND,
                "no such route",
            )
            .into_response(),
        )
    }
}

fn cors(cfg: &Config) -> Option<CorsLayer> {
    if cfg.cors_origins.is_empty() {
        return None;
    }
    let base = CorsLayer::new()
        .allow_methods([Method::GET, Method::POST, Method::PUT, Method::DELETE])
        .allow_headers([
            header::AUTHORIZATION,
            header::CONTENT_TYPE,
            header::RANGE,
            header::HeaderName::from_static("last-event-id"),
        ])
        .expose_headers([
            header::CONTENT_RANGE,
            header::CONTENT_LENGTH,
            header::ETAG,
            header::LOCATION,
        ])
        .max_age(Duration::from_secs(600));
    if cfg.cors_origins.iter().any(|o| o.trim() == "*") {
        return Some(base.allow_origin(Any));
    }
    let origins: Vec<HeaderValue> = cfg
        .cors_origins
        .iter()
        // Browsers send an origin lowercased, without a trailing slash.
        .filter_map(|o| {
            HeaderValue::from_str(&o.trim().trim_end_matches('/').to_ascii_lowercase()).ok()
        })
        .collect();
    Some(base.allow_origin(AllowOrigin::list(origins)))
}

/// Gzip JSON, text and the dashboard's assets; never event streams (they
/// must flush per event) nor binary downloads (Range must address the bytes).
fn compressible(
    _status: StatusCode,
    _version: axum::http::Version,
    headers: &HeaderMap,
    _ext: &axum::http::Extensions,
) -> bool {
    let ct = headers
        .get(header::CONTENT_TYPE)
        .and_then(|v| v.to_str().ok())
        .unwrap_or("");
    let big_enough = headers
        .get(header::CONTENT_LENGTH)
        .and_then(|v| v.to_str().ok())
        .and_then(|v| v.parse::<u64>().ok())
        .is_none_or(|n| n >= 256);
    big_enough
        && !headers.contains_key(header::CONTENT_RANGE)
        && (ct.starts_with("application/json")
            || ct.starts_with("text/html")
            || ct.starts_with("text/css")
            || ct.starts_with("text/plain")
            || ct.starts_with("application/javascript")
            || ct.starts_with("text/javascript")
            || ct.starts_with("image/svg+xml"))
}

/// Statuses produced by layers or the router itself (405, 408, 413 …) get
/// the JSON error body too.
async fn json_errors(resp: Response) -> Response {
    let status = resp.status();
    if !(status.is_client_error() || status.is_server_error()) {
        return resp;
    }
    let is_json = resp
        .headers()
        .get(header::CONTENT_TYPE)
        .and_then(|v| v.to_str().ok())
        .is_some_and(|ct| ct.starts_with("application/json"));
    if is_json {
        return resp;
    }
    let allow = resp.headers().get(header::ALLOW).cloned();
    let mut out = for_status(status).into_response();
    if let Some(a) = allow {
        out.headers_mut().insert(header::ALLOW, a);
    }
    out
}

fn panic_response(err: Box<dyn std::any::Any + Send + 'static>) -> Response {
    let what = err
        .downcast_ref::<String>()
        .map(String::as_str)
        .or_else(|| err.downcast_ref::<&str>().copied())
        .unwrap_or("unknown panic");
    ApiError::internal("handling the request (a handler panicked)", what).into_response()
}

/// Middleware: time every request, labelled by its route template (not the
/// raw path, so ids do not explode the label set).
async fn track_metrics(State(state): State<AppState>, req: Request, next: Next) -> Response {
    let start = Instant::now();
    let method = req.method().clone();
    let route = req
        .extensions()
        .get::<MatchedPath>()
        .map_or(UNMATCHED, |m| m.as_str())
        .to_string();
    let resp = next.run(req).await;
    state.metrics.record(
        &method,
        &route,
        resp.status().as_u16(),
        start.elapsed().as_secs_f64(),
    );
    resp
}
