//! Request counters and latency histograms for `/metrics` (Prometheus text
//! format); the job gauges are read from the database at scrape time.
//!
//! Every label comes from a bounded set, so no request can grow the page:
//! methods outside the standard ones count as `other` ([`method_label`]),
//! routes are templates or [`UNMATCHED`], statuses are the server's own.

use std::collections::BTreeMap;
use std::fmt::Write as _;
use std::sync::Mutex;

use axum::http::Method;

/// The route label of requests that matched no route (any path).
pub const UNMATCHED: &str = "unmatched";

/// The method label: the standard methods by name, anything else `other`
/// (a client may send any token as a method; each would be a new series).
pub fn method_label(m: &Method) -> &'static str {
    match *m {
        Method::GET => "GET",
        Method::HEAD => "HEAD",
        Method::POST => "POST",
        Method::PUT => "PUT",
        Method::DELETE => "DELETE",
        Method::OPTIONS => "OPTIONS",
        Method::PATCH => "PATCH",
        Method::TRACE => "TRACE",
        Method::CONNECT => "CONNECT",
        _ => "other",
    }
}

/// Upper bounds of the latency buckets, seconds.
const BUCKETS: [f64; 12] = [
    0.001, 0.0025, 0.005, 0.01, 0.025, 0.05, 0.1, 0.25, 0.5, 1.0, 5.0, 30.0,
];

#[derive(Debug, Default)]
struct Series {
    count: u64,
    sum_s: f64,
    buckets: [u64; BUCKETS.len()],
}

#[derive(Debug, Default)]
pub struct Metrics {
    // (method, route, status) → requests; (method, route) → latency.
    requests: Mutex<BTreeMap<(&'static str, String, u16), u64>>,
    latency: Mutex<BTreeMap<(&'static str, String), Series>>,
}

impl Metrics {
    /// `route` is a route template (`/v1/jobs/{id}`) or [`UNMATCHED`], never
    /// a raw path.
    pub fn record(&self, method: &Method, route: &str, status: u16, seconds: f64) {
        let method = method_label(method);
        if let Ok(mut m) = self.requests.lock() {
            *m.entry((method, route.to_string(), status)).or_default() += 1;
        }
        if let Ok(mut m) = self.latency.lock() {
            let s = m.entry((method, route.to_string())).or_default();
            s.count += 1;
            s.sum_s += seconds;
            for (i, b) in BUCKETS.iter().enumerate() {
                if seconds <= *b {
                    s.buckets[i] += 1;
                }
            }
        }
    }

    /// Appends the request families in Prometheus text format.
    pub fn render(&self, out: &mut String) {
        out.push_str("# HELP aerosph_http_requests_total HTTP requests by route and status.\n");
        out.push_str("# TYPE aerosph_http_requests_total counter\n");
        if let Ok(m) = self.requests.lock() {
            for ((method, route, status), n) in m.iter() {
                let _ = writeln!(
                    out,
                    "aerosph_http_requests_total{{method=\"{method}\",route=\"{}\",status=\"{status}\"}} {n}",
                    escape(route)
                );
            }
        }
        out.push_str("# HELP aerosph_http_request_duration_seconds Time to the response head.\n");
        out.push_str("# TYPE aerosph_http_request_duration_seconds histogram\n");
        if let Ok(m) = self.latency.lock() {
            for ((method, route), s) in m.iter() {
                let labels = format!("method=\"{method}\",route=\"{}\"", escape(route));
                for (i, b) in BUCKETS.iter().enumerate() {
                    let _ = writeln!(
                        out,
                        "aerosph_http_request_duration_seconds_bucket{{{labels},le=\"{b}\"}} {}",
                        s.buckets[i]
                    );
                }
                let _ = writeln!(
                    out,
                    "aerosph_http_request_duration_seconds_bucket{{{labels},le=\"+Inf\"}} {}",
                    s.count
                );
                let _ = writeln!(
                    out,
                    "aerosph_http_request_duration_seconds_sum{{{labels}}} {}",
                    s.sum_s
                );
                let _ = writeln!(
                    out,
                    "aerosph_http_request_duration_seconds_count{{{labels}}} {}",
                    s.count
                );
            }
        }
    }
}

pub fn escape(s: &str) -> String {
    s.replace('\\', "\\\\")
        .replace('"', "\\\"")
        .replace('\n', "\\n")
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn odd_methods_share_one_series() {
        let m = Metrics::default();
        for i in 0..100 {
            let odd = Method::from_bytes(format!("X{i:04}{}", "A".repeat(200)).as_bytes()).unwrap();
            m.record(&odd, "/healthz", 405, 0.001);
        }
        m.record(&Method::GET, "/healthz", 200, 0.001);
        let mut out = String::new();
        m.render(&mut out);
        assert!(out.contains(
            "aerosph_http_requests_total{method=\"other\",route=\"/healthz\",status=\"405\"} 100"
        ));
        assert!(!out.contains("AAAA"), "no method name leaks into a label");
        assert_eq!(out.matches("_count{").count(), 2, "{out}");
    }
}
