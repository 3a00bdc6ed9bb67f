//! Load generator: N concurrent pollers of `GET /v1/jobs/{id}` against a
//! running aerosph server on loopback; prints p50/p90/p99/max latency and
//! throughput as one JSON line. Bounded in count and time.
//!
//! cargo run --release -p aerosph-devtools --example http-pollers -- \
//!     --url http://127.0.0.1:8080 --job <id> [--token T] [--pollers 200]
//!     [--interval-ms 100] [--seconds 20] [--max-requests 400000]
//!
//! `--interval-ms 0` polls back to back (closed loop, saturation). `--url`
//! may be repeated (several servers on one database): poller i polls url
//! i mod n, as a round-robin balancer would place its connection.

use std::time::{Duration, Instant};

struct Opts {
    urls: Vec<String>,
    job: String,
    token: Option<String>,
    pollers: usize,
    interval: Duration,
    seconds: f64,
    max_requests: usize,
}

fn parse() -> Result<Opts, String> {
    let mut o = Opts {
        urls: Vec::new(),
        job: String::new(),
        token: None,
        pollers: 200,
        interval: Duration::from_millis(100),
        seconds: 20.0,
        max_requests: 400_000,
    };
    let mut args = std::env::args().skip(1);
    while let Some(a) = args.next() {
        let mut v = || args.next().ok_or_else(|| format!("{a} needs a value"));
        match a.as_str() {
            "--url" => o.urls.push(v()?),
            "--job" => o.job = v()?,
            "--token" => o.token = Some(v()?),
            "--pollers" => o.pollers = v()?.parse().map_err(|e| format!("--pollers: {e}"))?,
            "--interval-ms" => {
                o.interval =
                    Duration::from_millis(v()?.parse().map_err(|e| format!("--interval-ms: {e}"))?)
            }
            "--seconds" => o.seconds = v()?.parse().map_err(|e| format!("--seconds: {e}"))?,
            "--max-requests" => {
                o.max_requests = v()?.parse().map_err(|e| format!("--max-requests: {e}"))?
            }
            other => return Err(format!("unknown argument {other}")),
        }
    }
    if o.urls.is_empty() || o.job.is_empty() {
        return Err("--url and --job are required".into());
    }
    for url in &o.urls {
        let host = reqwest::Url::parse(url).map_err(|e| format!("--url: {e}"))?;
        let loopback = matches!(
            host.host_str(),
            Some("127.0.0.1" | "localhost" | "[::1]" | "::1")
        );
        if !loopback {
            return Err("this load generator only targets loopback servers".into());
        }
    }
    if o.urls.len() > 16 {
        return Err("at most 16 --url".into());
    }
    if !(o.seconds > 0.0 && o.seconds <= 120.0) || o.pollers == 0 || o.pollers > 2000 {
        return Err("--seconds must be in (0, 120] and --pollers in 1 … 2000".into());
    }
    Ok(o)
}

fn pct(sorted: &[f64], p: f64) -> f64 {
    if sorted.is_empty() {
        return f64::NAN;
    }
    let i = ((p / 100.0) * (sorted.len() - 1) as f64).round() as usize;
    sorted[i.min(sorted.len() - 1)]
}

#[tokio::main]
async fn main() -> Result<(), String> {
    let o = parse()?;
    let urls: Vec<String> = o
        .urls
        .iter()
        .map(|u| format!("{}/v1/jobs/{}", u.trim_end_matches('/'), o.job))
        .collect();
    let budget = o.max_requests / o.pollers;
    let end = Instant::now() + Duration::from_secs_f64(o.seconds);
    let started = Instant::now();
    let mut tasks = Vec::new();
    for i in 0..o.pollers {
        // One client (and so one keep-alive connection) per poller, like
        // 200 separate dashboards or scripts.
        let client = reqwest::Client::builder()
            .pool_max_idle_per_host(1)
            .build()
            .map_err(|e| e.to_string())?;
        let url = urls[i % urls.len()].clone();
        let token = o.token.clone();
        let interval = o.interval;
        tasks.push(tokio::spawn(async move {
            // Spread the first polls over one interval so they do not arrive in lockstep.
            let offset = interval.mul_f64(i as f64 / 200.0 % 1.0);
            tokio::time::sleep(offset).await;
            let mut lat = Vec::with_capacity(budget.min(100_000));
            let mut errors = 0usize;
            let mut next = Instant::now();
            while Instant::now() < end && lat.len() + errors < budget {
                let t0 = Instant::now();
                let mut rb = client.get(&url);
                if let Some(t) = &token {
                    rb = rb.bearer_auth(t);
                }
                match rb.send().await {
                    Ok(r) if r.status().is_success() => match r.bytes().await {
                        Ok(_) => lat.push(t0.elapsed().as_secs_f64() * 1e3),
                        Err(_) => errors += 1,
                    },
                    _ => errors += 1,
                }
                if !interval.is_zero() {
                    next += interval;
                    let now = Instant::now();
                    if next > now {
                        tokio::time::sleep(next - now).await;
                    } else {
                        next = now;
                    }
                }
            }
            (lat, errors)
        }));
    }
    let mut all = Vec::new();
    let mut errors = 0;
    for t in tasks {
        let (l, e) = t.await.map_err(|e| e.to_string())?;
        all.extend(l);
        errors += e;
    }
    let wall = started.elapsed().as_secs_f64();
    all.sort_by(|a, b| a.total_cmp(b));
    println!(
        "{{\"servers\":{},\"pollers\":{},\"interval_ms\":{},\"requests\":{},\"errors\":{},\"wall_s\":{:.2},\"req_per_s\":{:.0},\"p50_ms\":{:.3},\"p90_ms\":{:.3},\"p99_ms\":{:.3},\"max_ms\":{:.3}}}",
        urls.len(),
        o.pollers,
        o.interval.as_millis(),
        all.len(),
        errors,
        wall,
        all.len() as f64 / wall,
        pct(&all, 50.0),
        pct(&all, 90.0),
        pct(&all, 99.0),
        all.last().copied().unwrap_or(f64::NAN)
    );
    Ok(())
}
