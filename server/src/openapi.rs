//! `/v1/openapi.json`, generated from the handler annotations and the
//! `aerosph-api` types (utoipa), so the document cannot drift from the code.
//! Its own handler lives here, so the routes never import this module.

use aerosph_api::codes;
use axum::Json;
use axum::response::{IntoResponse, Response};
use serde_json::{Value, json};
use utoipa::openapi::path::{Operation, PathItem};
use utoipa::openapi::schema::{
    ArrayItems, KnownFormat, ObjectBuilder, Schema, SchemaFormat, SchemaType, Type,
};
use utoipa::openapi::security::{HttpAuthScheme, HttpBuilder, SecurityRequirement, SecurityScheme};
use utoipa::openapi::{Content, Ref, RefOr, ResponseBuilder};
use utoipa::{Modify, OpenApi};

use crate::routes;

#[derive(OpenApi)]
#[openapi(
    info(
        title = "aerosph",
        description = "Wind in and around large buildings with a GPU SPH solver, as a job service. \
            Client tokens use /v1/models and /v1/jobs; worker tokens use /v1/worker/*; \
            send them as `Authorization: Bearer <token>`. Every error is \
            {\"error\":{\"code\",\"message\",\"details\"}}."
    ),
    paths(
        routes::ops::healthz,
        routes::ops::metrics,
        serve,
        routes::models::upload,
        routes::models::list,
        routes::models::get,
        routes::models::download,
        routes::models::delete,
        routes::jobs::submit,
        routes::jobs::estimate,
        routes::jobs::list,
        routes::jobs::get,
        routes::jobs::cancel,
        routes::jobs::events,
        routes::artifacts::list,
        routes::artifacts::download,
        routes::worker::claim,
        routes::worker::heartbeat,
        routes::artifacts::upload,
        routes::artifacts::worker_download,
        routes::worker::complete,
        routes::worker::fail,
        routes::worker::release,
        routes::models::worker_download,
        routes::studies::submit,
        routes::studies::list,
        routes::studies::get,
        routes::studies::cancel,
        routes::studies::events,
        routes::studies::artifacts,
        routes::studies::download,
        routes::studies::fit_climate,
        routes::studies::get_climate,
        routes::comparisons::submit,
        routes::comparisons::list,
        routes::comparisons::get,
        routes::comparisons::cancel,
    ),
    components(schemas(
        aerosph_api::StateEvent,
        aerosph_api::LogEvent,
        aerosph_api::Progress,
        aerosph_api::EventKind,
        aerosph_api::FieldError,
        aerosph_api::ErrorBody,
    )),
    modifiers(&BearerAuth, &ErrorResponses),
    tags(
        (name = "models", description = "STL geometry"),
        (name = "jobs", description = "Simulations, their events and artifacts"),
        (name = "studies", description = "Comfort studies: many directions, one comfort map; fitted climates"),
        (name = "comparisons", description = "One scenario with and without its ventilation devices: two jobs and the answer"),
        (name = "worker", description = "The protocol remote GPU/CPU workers speak"),
        (name = "operations", description = "Health, metrics, this document"),
    )
)]
struct ApiDoc;

struct BearerAuth;

impl Modify for BearerAuth {
    fn modify(&self, openapi: &mut utoipa::openapi::OpenApi) {
        let components = openapi.components.get_or_insert_with(Default::default);
        for name in ["client_token", "worker_token"] {
            components.add_security_scheme(
                name,
                SecurityScheme::Http(HttpBuilder::new().scheme(HttpAuthScheme::Bearer).build()),
            );
        }
    }
}

/// The token each operation needs, as `app.rs` groups the routes.
fn token_for(path: &str) -> Option<&'static str> {
    if path.starts_with("/v1/worker/") {
        Some("worker_token")
    } else if [
        "/v1/models",
        "/v1/jobs",
        "/v1/studies",
        "/v1/climates",
        "/v1/comparisons",
    ]
    .iter()
    .any(|p| path.starts_with(p))
    {
        Some("client_token")
    } else {
        None
    }
}

fn operations_mut(item: &mut PathItem) -> impl Iterator<Item = &mut Operation> {
    [
        &mut item.get,
        &mut item.put,
        &mut item.post,
        &mut item.delete,
        &mut item.patch,
    ]
    .into_iter()
    .flatten()
}

/// Every operation's security and its error responses: each status of 400
/// and above carries the one error body, with an example of it; protected
/// operations also answer 401, every operation 403 (a foreign Origin), 421
/// (a foreign Host) and 500.
struct ErrorResponses;

impl Modify for ErrorResponses {
    fn modify(&self, openapi: &mut utoipa::openapi::OpenApi) {
        for (path, item) in openapi.paths.paths.iter_mut() {
            for op in operations_mut(item) {
                secure(op, token_for(path));
                if let Some(body) = op.request_body.as_mut() {
                    body.content.values_mut().for_each(bytes_as_binary);
                }
                for (status, resp) in op.responses.responses.iter_mut() {
                    let RefOr::T(resp) = resp else { continue };
                    resp.content.values_mut().for_each(bytes_as_binary);
                    if let Some(example) = error_example(status, path) {
                        if resp.description.is_empty() {
                            resp.description = reason(status).to_string();
                        }
                        let content = error_content(example);
                        resp.content.insert("application/json".to_string(), content);
                    }
                }
            }
        }
    }
}

/// The operation's token, and the statuses every operation may answer: 403
/// and 421 (`origin_guard`), 500, and 401 where a token is needed.
fn secure(op: &mut Operation, token: Option<&str>) {
    let mut added = vec!["403", "421", "500"];
    if let Some(name) = token {
        op.security = Some(vec![SecurityRequirement::new(name, Vec::<String>::new())]);
        added.push("401");
    }
    for status in added {
        op.responses
            .responses
            .entry(status.to_string())
            .or_insert_with(|| ResponseBuilder::new().description(reason(status)).into());
    }
}

/// utoipa types a `Vec<u8>` body as an array of integers; on the wire it is
/// raw bytes, a binary string.
fn bytes_as_binary(content: &mut Content) {
    let is_bytes = matches!(&content.schema, Some(RefOr::T(Schema::Array(a)))
        if matches!(&a.items, ArrayItems::RefOrSchema(i)
            if matches!(i.as_ref(), RefOr::T(Schema::Object(o))
                if matches!(o.schema_type, SchemaType::Type(Type::Integer)))));
    if is_bytes {
        let binary = ObjectBuilder::new()
            .schema_type(Type::String)
            .format(Some(SchemaFormat::KnownFormat(KnownFormat::Binary)));
        content.schema = Some(binary.into());
    }
}

fn error_content(example: Value) -> Content {
    let mut c = Content::new(Some(Ref::from_schema_name("ErrorBody")));
    c.example = Some(example);
    c
}

fn reason(status: &str) -> &'static str {
    match status {
        "400" => "malformed request",
        "401" => "no or wrong bearer token",
        "403" => "a token of the other kind, or a foreign web origin",
        "404" => "unknown id",
        "409" => "state conflict",
        "410" => "deleted by the retention period",
        "413" => "body too large",
        "415" => "wrong media type",
        "416" => "the Range does not fit the file",
        "421" => "the Host is not one this server answers to",
        "422" => "valid JSON that fails validation",
        "503" => "not ready",
        _ => "error",
    }
}

/// An error body as the server sends it for this status, or `None` for a
/// success status.
fn error_example(status: &str, path: &str) -> Option<Value> {
    let worker = path.starts_with("/v1/worker/");
    let (code, message, details) = match status {
        "400" if path == "/v1/models" => (
            codes::INVALID_STL,
            "binary STL truncated at byte 484: header declares 12 triangles, file ends inside triangle 9",
            json!({"bytes": 484}),
        ),
        "400" => (
            codes::MALFORMED_BODY,
            "the body is not valid JSON: expected `,` or `}` at line 1 column 17",
            json!({}),
        ),
        "401" if worker => (
            codes::UNAUTHORIZED,
            "send Authorization: Bearer <worker token>",
            json!({}),
        ),
        "401" => (
            codes::UNAUTHORIZED,
            "send Authorization: Bearer <client token>",
            json!({}),
        ),
        "403" if worker => (
            codes::FORBIDDEN,
            "a client token may not use /v1/worker/*",
            json!({}),
        ),
        "403" if token_for(path).is_some() => (
            codes::FORBIDDEN,
            "a worker token may only use /v1/worker/*",
            json!({}),
        ),
        "403" => (
            codes::FORBIDDEN,
            "requests from the web origin https://evil.example are refused (same origin only; \
             allow others with --cors-origin)",
            json!({}),
        ),
        "404" => (
            codes::NOT_FOUND,
            "no job with id 0193a2f0-7c1e-7d2a-9f00-5b1c2d3e4f50",
            json!({}),
        ),
        "409" if worker => (
            codes::LEASE_LOST,
            "the lease on job 0193a2f0-7c1e-7d2a-9f00-5b1c2d3e4f50 is not held by this token \
             (expired, cancelled or reclaimed); stop the job",
            json!({}),
        ),
        "409" => (
            codes::CONFLICT,
            "job 0193a2f0-7c1e-7d2a-9f00-5b1c2d3e4f50 already succeeded; only queued or running jobs can be cancelled",
            json!({}),
        ),
        "410" => (
            codes::OUTPUTS_EXPIRED,
            "the outputs of job 0193a2f0-7c1e-7d2a-9f00-5b1c2d3e4f50 were deleted at \
             2026-12-01T10:00:00Z by the server's retention period (--retention-days); \
             resubmit the job to compute them again",
            json!({"name": "result.mcap"}),
        ),
        "413" => (
            codes::TOO_LARGE,
            "the body is larger than the limit of 1048576 bytes",
            json!({"limit_bytes": 1_048_576}),
        ),
        "415" => (
            codes::UNSUPPORTED_MEDIA_TYPE,
            "send the body as JSON with Content-Type: application/json",
            json!({}),
        ),
        "416" => (
            codes::RANGE_NOT_SATISFIABLE,
            "the requested range does not fit the file of 4096 bytes",
            json!({"bytes": 4096}),
        ),
        "421" => (
            codes::MISDIRECTED_REQUEST,
            "this server does not answer to the host evil.example:8080; address it by its \
             listen address or a name configured with --allowed-host",
            json!({}),
        ),
        "422" => (
            codes::VALIDATION_FAILED,
            "wind.speed_m_s: must be greater than 0 m/s and at most 100 m/s, got 0",
            json!({"field": "wind.speed_m_s",
                   "errors": [{"field": "wind.speed_m_s", "message": "must be greater than 0 m/s and at most 100 m/s, got 0"}]}),
        ),
        "500" => (
            codes::INTERNAL,
            "internal error while using the database",
            json!({}),
        ),
        "503" if path == "/v1/models" => (
            codes::NOT_READY,
            "2 model uploads are being validated; try again shortly",
            json!({"max_concurrent_uploads": 2}),
        ),
        "503" => (
            codes::NOT_READY,
            "the database is not answering: pool timed out",
            json!({}),
        ),
        _ => return None,
    };
    Some(json!({"error": {"code": code, "message": message, "details": details}}))
}

pub fn document() -> utoipa::openapi::OpenApi {
    let mut doc = ApiDoc::openapi();
    doc.info.version = env!("CARGO_PKG_VERSION").to_string();
    doc
}

/// This API as an OpenAPI 3.1 document.
#[utoipa::path(get, path = "/v1/openapi.json", tag = "operations", operation_id = "openapi",
    responses((status = 200, content_type = "application/json", body = Object)))]
pub async fn serve() -> Response {
    Json(document()).into_response()
}
