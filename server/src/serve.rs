//! The accept loop. `axum::serve` gives hyper no timer, so hyper's
//! header-read timeout never fires and a client that drip-feeds its headers
//! (or holds an idle keep-alive connection) keeps a connection forever.
//! Here every connection gets the timer and `header_read_timeout`; HTTP/2
//! connections are pinged at that interval and closed when a ping goes
//! unanswered. Shutdown is graceful: stop accepting, let each connection
//! finish its requests, wait for all of them.

use std::pin::pin;
use std::time::Duration;

use axum::Router;
use axum::serve::Listener;
use hyper_util::rt::{TokioExecutor, TokioIo, TokioTimer};
use hyper_util::server::conn::auto::Builder;
use hyper_util::service::TowerToHyperService;
use tokio::net::TcpListener;
use tokio_util::sync::CancellationToken;
use tokio_util::task::TaskTracker;

/// Serves `app` on `listener` until `stop`, then waits for open connections.
pub async fn serve(
    mut listener: TcpListener,
    app: Router,
    header_read_timeout: Duration,
    stop: CancellationToken,
) {
    let connections = TaskTracker::new();
    loop {
        // axum's `Listener::accept` retries failed accepts (e.g. out of fds).
        let (io, peer) = tokio::select! {
            conn = Listener::accept(&mut listener) => conn,
            _ = stop.cancelled() => break,
        };
        let service = TowerToHyperService::new(app.clone());
        let stop = stop.clone();
        connections.spawn(async move {
            let mut builder = Builder::new(TokioExecutor::new());
            builder
                .http1()
                .timer(TokioTimer::new())
                .header_read_timeout(header_read_timeout);
            builder
                .http2()
                .timer(TokioTimer::new())
                .keep_alive_interval(header_read_timeout)
                .keep_alive_timeout(header_read_timeout);
            let mut conn = pin!(builder.serve_connection_with_upgrades(TokioIo::new(io), service));
            let result = tokio::select! {
                r = conn.as_mut() => r,
                _ = stop.cancelled() => {
                    conn.as_mut().graceful_shutdown();
                    conn.await
                }
            };
            if let Err(e) = result {
                tracing::debug!(%peer, error = %e, "connection ended with an error");
            }
        });
    }
    drop(listener);
    connections.close();
    connections.wait().await;
}
