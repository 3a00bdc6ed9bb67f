//! The web dashboard: static HTML, CSS and JavaScript compiled into the
//! binary (no build step, no CDN, works offline). It is stateless: the page
//! talks to the JSON API and the SSE streams from the browser, sending the
//! client token from localStorage when one is set, so the same auth rules
//! apply to it as to any script.

use axum::Router;
use axum::http::{HeaderValue, header};
use axum::response::{IntoResponse, Response};
use axum::routing::get;

const INDEX_HTML: &str = include_str!("../assets/index.html");
const APP_JS: &str = include_str!("../assets/app.js");
const APP_CSS: &str = include_str!("../assets/app.css");
const ICON_SVG: &str = include_str!("../assets/icon.svg");

/// Content-Security-Policy of the page: everything from this origin only;
/// images may also be `blob:` (slice images fetched with the token).
const CSP: &str = "default-src 'self'; img-src 'self' blob: data:; style-src 'self'; \
                   script-src 'self'; connect-src 'self'; frame-ancestors 'none'; base-uri 'none'";

fn asset(body: &'static str, content_type: &'static str) -> Response {
    (
        [
            (header::CONTENT_TYPE, HeaderValue::from_static(content_type)),
            // Assets change with the binary; revalidate rather than serve stale.
            (header::CACHE_CONTROL, HeaderValue::from_static("no-cache")),
            (
                header::CONTENT_SECURITY_POLICY,
                HeaderValue::from_static(CSP),
            ),
            (
                header::X_CONTENT_TYPE_OPTIONS,
                HeaderValue::from_static("nosniff"),
            ),
        ],
        body,
    )
        .into_response()
}

async fn index() -> Response {
    asset(INDEX_HTML, "text/html; charset=utf-8")
}

async fn app_js() -> Response {
    asset(APP_JS, "text/javascript; charset=utf-8")
}

async fn app_css() -> Response {
    asset(APP_CSS, "text/css; charset=utf-8")
}

async fn icon() -> Response {
    asset(ICON_SVG, "image/svg+xml")
}

/// `/` (the page), `/assets/app.js`, `/assets/app.css`, `/assets/icon.svg`.
/// The page routes itself with the URL fragment (`#/jobs/<id>`, `#/new`),
/// so these are the only server paths it needs.
pub fn router() -> Router {
    Router::new()
        .route("/", get(index))
        .route("/assets/app.js", get(app_js))
        .route("/assets/app.css", get(app_css))
        .route("/assets/icon.svg", get(icon))
}

#[cfg(test)]
mod tests {
    use super::*;
    use axum::body::Body;
    use axum::http::{Request, StatusCode};
    use http_body_util::BodyExt;
    use tower::ServiceExt;

    async fn get_path(path: &str) -> (StatusCode, String, String) {
        let res = router()
            .oneshot(Request::get(path).body(Body::empty()).unwrap())
            .await
            .unwrap();
        let status = res.status();
        let ct = res
            .headers()
            .get(header::CONTENT_TYPE)
            .and_then(|v| v.to_str().ok())
            .unwrap_or("")
            .to_string();
        let body = res.into_body().collect().await.unwrap().to_bytes();
        (status, ct, String::from_utf8_lossy(&body).into_owned())
    }

    #[tokio::test]
    async fn serves_page_and_assets_it_references() {
        let (status, ct, html) = get_path("/").await;
        assert_eq!(status, StatusCode::OK);
        assert!(ct.starts_with("text/html"));
        for path in ["/assets/app.js", "/assets/app.css", "/assets/icon.svg"] {
            assert!(html.contains(path), "page references {path}");
            let (status, _, body) = get_path(path).await;
            assert_eq!(status, StatusCode::OK, "{path}");
            assert!(!body.is_empty());
        }
        // Offline: nothing is loaded from another origin.
        assert!(!html.contains("http://") && !html.contains("https://"));
        let (_, _, js) = get_path("/assets/app.js").await;
        assert!(!js.contains("https://"));
        let (status, _, _) = get_path("/assets/missing.js").await;
        assert_eq!(status, StatusCode::NOT_FOUND);
    }
}
