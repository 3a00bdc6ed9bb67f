//! Refuses what a foreign web page can make a browser send to this server:
//! a `Host` that is not this server's name (DNS rebinding: `evil.example`
//! resolved to 127.0.0.1) answers 421, an `Origin` that is neither this
//! server's own nor a configured CORS origin answers 403. The dashboard
//! (same origin), curl, scripts and workers pass both checks.
//!
//! The Host check applies when the server listens on a loopback address or
//! when allowed hosts are configured; a non-loopback listener without them
//! (tokens are required there) takes any Host. The listen address itself
//! and `127.0.0.1`, `localhost`, `[::1]` at the listen port are always
//! allowed, so embedded and local workers keep working.

use std::net::SocketAddr;
use std::sync::Arc;

use aerosph_api::codes;
use axum::extract::{Request, State};
use axum::http::uri::{Authority, Scheme};
use axum::http::{StatusCode, Uri, header};
use axum::middleware::Next;
use axum::response::{IntoResponse, Response};

use crate::error::ApiError;

/// Longest piece of a refused header quoted back in the error message.
const QUOTE_MAX: usize = 100;

/// A name requests may address: `host` on `port`, or on any port.
#[derive(Debug, Clone, PartialEq, Eq)]
struct HostRule {
    host: String,
    port: Option<u16>,
}

impl HostRule {
    /// `name`, `name:port`, `1.2.3.4:port` or `[::1]:port`; `None` if it is
    /// not an authority (`Config::check` refuses those at start).
    fn parse(s: &str) -> Option<HostRule> {
        let a: Authority = s.trim().parse().ok()?;
        if a.as_str().contains('@') {
            return None;
        }
        Some(HostRule {
            host: a.host().to_ascii_lowercase(),
            port: a.port_u16(),
        })
    }

    fn matches(&self, host: &RequestHost) -> bool {
        self.host == host.name && (self.port.is_none() || self.port == Some(host.port_or(80)))
    }
}

/// The authority a request addresses, lowercased.
#[derive(Debug)]
struct RequestHost {
    name: String,
    port: Option<u16>,
    /// `name[:port]` as sent, for the same-origin comparison.
    raw: String,
}

impl RequestHost {
    /// The request target's authority (absolute form, HTTP/2) or else the
    /// `Host` header, as RFC 9112 § 3.2.3 orders them.
    fn of(req: &Request) -> Option<RequestHost> {
        let authority = match req.uri().authority() {
            Some(a) => a.clone(),
            None => req
                .headers()
                .get(header::HOST)?
                .to_str()
                .ok()?
                .parse()
                .ok()?,
        };
        Some(RequestHost {
            name: authority.host().to_ascii_lowercase(),
            port: authority.port_u16(),
            raw: authority.as_str().to_ascii_lowercase(),
        })
    }

    fn port_or(&self, default: u16) -> u16 {
        self.port.unwrap_or(default)
    }
}

/// What the guard lets in; built once from the configuration.
#[derive(Debug)]
pub struct OriginGuard {
    /// `None`: any Host (a non-loopback listener with no allowed hosts).
    hosts: Option<Vec<HostRule>>,
    /// `--cors-origin '*'`: any Origin.
    any_origin: bool,
    /// Configured CORS origins, lowercased, without a trailing `/`.
    origins: Vec<String>,
}

impl OriginGuard {
    /// `listen` is the bound address (its real port, not 0).
    pub fn new(listen: SocketAddr, allowed_hosts: &[String], cors_origins: &[String]) -> Self {
        let enforce = listen.ip().is_loopback() || !allowed_hosts.is_empty();
        let hosts = enforce.then(|| {
            let port = listen.port();
            let own = (!listen.ip().is_unspecified()).then(|| listen.to_string());
            ["127.0.0.1", "localhost", "[::1]"]
                .iter()
                .map(|h| format!("{h}:{port}"))
                .chain(own)
                .chain(allowed_hosts.iter().cloned())
                .filter_map(|s| HostRule::parse(&s))
                .collect()
        });
        OriginGuard {
            hosts,
            any_origin: cors_origins.iter().any(|o| o.trim() == "*"),
            origins: cors_origins.iter().map(|o| normalize_origin(o)).collect(),
        }
    }

    /// `Ok` for a request this server should handle, else the refusal.
    pub fn check(&self, req: &Request) -> Result<(), ApiError> {
        let host = RequestHost::of(req);
        if let Some(rules) = &self.hosts {
            let allowed = host
                .as_ref()
                .is_some_and(|h| rules.iter().any(|r| r.matches(h)));
            if !allowed {
                return Err(misdirected(req));
            }
        }
        match req.headers().get(header::ORIGIN) {
            None => Ok(()),
            Some(origin) => {
                let origin = origin.to_str().unwrap_or("");
                if self.origin_allowed(origin, host.as_ref()) {
                    Ok(())
                } else {
                    Err(cross_origin(origin))
                }
            }
        }
    }

    fn origin_allowed(&self, origin: &str, host: Option<&RequestHost>) -> bool {
        self.any_origin
            || self.origins.contains(&normalize_origin(origin))
            || host.is_some_and(|h| same_origin(origin, h))
    }
}

/// An Origin names this very server: same host, and the same port (the
/// origin's scheme default stands for a Host without a port, as behind a
/// TLS proxy).
fn same_origin(origin: &str, host: &RequestHost) -> bool {
    let Ok(uri) = origin.parse::<Uri>() else {
        return false;
    };
    let default = match uri.scheme() {
        Some(s) if *s == Scheme::HTTP => 80,
        Some(s) if *s == Scheme::HTTPS => 443,
        _ => return false,
    };
    let Some(a) = uri.authority() else {
        return false;
    };
    let origin_port = a.port_u16().unwrap_or(default);
    a.host().eq_ignore_ascii_case(&host.name) && origin_port == host.port_or(default)
}

fn normalize_origin(o: &str) -> String {
    o.trim().trim_end_matches('/').to_ascii_lowercase()
}

fn quote(s: &str) -> String {
    let mut q: String = s.chars().take(QUOTE_MAX).collect();
    if q.len() < s.len() {
        q.push('…');
    }
    q
}

fn misdirected(req: &Request) -> ApiError {
    let sent = RequestHost::of(req).map_or_else(|| "no Host".to_string(), |h| quote(&h.raw));
    ApiError::new(
        StatusCode::MISDIRECTED_REQUEST,
        codes::MISDIRECTED_REQUEST,
        format!(
            "this server does not answer to the host {sent}; address it by its listen address \
             or a name configured with --allowed-host"
        ),
    )
}

fn cross_origin(origin: &str) -> ApiError {
    ApiError::new(
        StatusCode::FORBIDDEN,
        codes::FORBIDDEN,
        format!(
            "requests from the web origin {} are refused (same origin only; allow others with \
             --cors-origin)",
            quote(origin)
        ),
    )
}

/// Middleware: the guard in front of every route.
pub async fn guard(State(g): State<Arc<OriginGuard>>, req: Request, next: Next) -> Response {
    match g.check(&req) {
        Ok(()) => next.run(req).await,
        Err(e) => e.into_response(),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn req(host: Option<&str>, origin: Option<&str>) -> Request {
        let mut b = Request::builder().uri("/v1/models");
        if let Some(h) = host {
            b = b.header(header::HOST, h);
        }
        if let Some(o) = origin {
            b = b.header(header::ORIGIN, o);
        }
        b.body(axum::body::Body::empty()).unwrap()
    }

    fn status(g: &OriginGuard, host: Option<&str>, origin: Option<&str>) -> u16 {
        g.check(&req(host, origin))
            .map_or_else(|e| e.status.as_u16(), |()| 200)
    }

    #[test]
    fn loopback_listener_answers_its_own_names_only() {
        let g = OriginGuard::new("127.0.0.1:8080".parse().unwrap(), &[], &[]);
        for ok in [
            "127.0.0.1:8080",
            "localhost:8080",
            "LOCALHOST:8080",
            "[::1]:8080",
        ] {
            assert_eq!(status(&g, Some(ok), None), 200, "{ok}");
        }
        for bad in [
            "evil.example:8080",
            "127.0.0.1:9090",
            "localhost",
            "127.0.0.1",
        ] {
            assert_eq!(status(&g, Some(bad), None), 421, "{bad}");
        }
        assert_eq!(status(&g, None, None), 421);
    }

    #[test]
    fn configured_names_without_a_port_match_any_port() {
        let hosts = ["aerosph.example.org".to_string(), "10.0.0.5:81".to_string()];
        let g = OriginGuard::new("127.0.0.1:8080".parse().unwrap(), &hosts, &[]);
        assert_eq!(status(&g, Some("aerosph.example.org"), None), 200);
        assert_eq!(status(&g, Some("aerosph.example.org:8443"), None), 200);
        assert_eq!(status(&g, Some("10.0.0.5:81"), None), 200);
        assert_eq!(status(&g, Some("10.0.0.5:82"), None), 421);
    }

    #[test]
    fn a_public_listener_checks_hosts_only_when_configured() {
        let open = OriginGuard::new("0.0.0.0:8080".parse().unwrap(), &[], &[]);
        assert_eq!(status(&open, Some("anything.example"), None), 200);
        let hosts = ["aerosph.example.org".to_string()];
        let named = OriginGuard::new("0.0.0.0:8080".parse().unwrap(), &hosts, &[]);
        assert_eq!(status(&named, Some("anything.example"), None), 421);
        assert_eq!(status(&named, Some("127.0.0.1:8080"), None), 200);
    }

    #[test]
    fn origins_must_be_this_server_or_configured() {
        let h = Some("127.0.0.1:8080");
        let g = OriginGuard::new("127.0.0.1:8080".parse().unwrap(), &[], &[]);
        assert_eq!(status(&g, h, Some("http://127.0.0.1:8080")), 200);
        assert_eq!(status(&g, h, Some("https://evil.example")), 403);
        assert_eq!(status(&g, h, Some("http://127.0.0.1:9999")), 403);
        assert_eq!(status(&g, h, Some("null")), 403);
        let cors = ["https://Dash.Example.org/".to_string()];
        let g = OriginGuard::new("127.0.0.1:8080".parse().unwrap(), &[], &cors);
        assert_eq!(status(&g, h, Some("https://dash.example.org")), 200);
        assert_eq!(status(&g, h, Some("https://evil.example")), 403);
        // Behind a TLS proxy: Host without a port, Origin with the scheme's.
        let hosts = ["aerosph.example.org".to_string()];
        let g = OriginGuard::new("127.0.0.1:8080".parse().unwrap(), &hosts, &[]);
        let proxied = Some("aerosph.example.org");
        assert_eq!(
            status(&g, proxied, Some("https://aerosph.example.org")),
            200
        );
        assert_eq!(
            status(&g, proxied, Some("https://aerosph.example.org:444")),
            403
        );
    }
}
