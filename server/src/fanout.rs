//! Cross-server wake-ups on Postgres: every server NOTIFYs its own queue
//! and event changes (the hub's outbox) on one channel and LISTENs to the
//! others', waking its long-polls and SSE streams, which then read the
//! database, the only state. A notification lost with a dropped connection
//! costs latency, never an event: after a reconnect every waiter is woken,
//! and SSE streams re-read every few seconds anyway.

use std::sync::Arc;
use std::time::Duration;

use sqlx::PgPool;
use sqlx::postgres::PgListener;
use tokio::task::JoinHandle;
use tokio_util::sync::CancellationToken;
use uuid::Uuid;

use crate::hub::{Changes, Hub};

/// The one channel all servers of a database share.
pub const CHANNEL: &str = "aerosph_wake";

/// How long to wait before retrying after a database error.
const RETRY: Duration = Duration::from_secs(1);

/// Starts forwarding this server's changes and listening for the others'.
pub fn spawn(pool: PgPool, hub: Arc<Hub>, stop: CancellationToken) -> Vec<JoinHandle<()>> {
    // Tells our own notifications (which come back to us) from the others'.
    let me = Uuid::new_v4().simple().to_string();
    vec![
        tokio::spawn(forward(pool.clone(), hub.clone(), me.clone(), stop.clone())),
        tokio::spawn(listen(pool, hub, me, stop)),
    ]
}

/// `"<server> q"`, `"<server> e"` or `"<server> qe"`.
fn payload(me: &str, queue: bool, events: bool) -> String {
    format!(
        "{me} {}{}",
        if queue { "q" } else { "" },
        if events { "e" } else { "" }
    )
}

/// What another server's payload wakes: `(queue, events)`; `None` for our
/// own or an unreadable one.
fn parse<'a>(payload: &'a str, me: &str) -> Option<(bool, bool)> {
    let (from, what): (&'a str, &'a str) = payload.split_once(' ')?;
    if from == me {
        return None;
    }
    Some((what.contains('q'), what.contains('e')))
}

async fn pause(stop: &CancellationToken) -> bool {
    tokio::select! {
        _ = tokio::time::sleep(RETRY) => true,
        _ = stop.cancelled() => false,
    }
}

/// One NOTIFY per burst of local changes (the watch channel coalesces them).
async fn forward(pool: PgPool, hub: Arc<Hub>, me: String, stop: CancellationToken) {
    let mut rx = hub.watch_outbox();
    let mut sent: Changes = *rx.borrow_and_update();
    loop {
        let now = *rx.borrow_and_update();
        if now != sent {
            let body = payload(&me, now.queue != sent.queue, now.events != sent.events);
            match sqlx::query("SELECT pg_notify($1, $2)")
                .bind(CHANNEL)
                .bind(body)
                .execute(&pool)
                .await
            {
                Ok(_) => sent = now,
                Err(e) => {
                    // `sent` stays, so the retry still names what changed.
                    tracing::warn!(error = %e, "could not notify the other servers");
                    if !pause(&stop).await {
                        return;
                    }
                    continue;
                }
            }
        }
        tokio::select! {
            r = rx.changed() => if r.is_err() { return },
            _ = stop.cancelled() => return,
        }
    }
}

async fn listen(pool: PgPool, hub: Arc<Hub>, me: String, stop: CancellationToken) {
    loop {
        match listener(&pool).await {
            Ok(mut l) => {
                // Whatever happened before we listened has been missed.
                hub.wake(true, true);
                loop {
                    tokio::select! {
                        r = l.try_recv() => match r {
                            Ok(Some(n)) => {
                                if let Some((q, e)) = parse(n.payload(), &me) {
                                    hub.wake(q, e);
                                }
                            }
                            // The connection dropped and was re-established.
                            Ok(None) => hub.wake(true, true),
                            Err(e) => {
                                tracing::warn!(error = %e, "lost the LISTEN connection");
                                break;
                            }
                        },
                        _ = stop.cancelled() => return,
                    }
                }
            }
            Err(e) => tracing::warn!(error = %e, "could not LISTEN for the other servers"),
        }
        if !pause(&stop).await {
            return;
        }
    }
}

async fn listener(pool: &PgPool) -> sqlx::Result<PgListener> {
    let mut l = PgListener::connect_with(pool).await?;
    l.listen(CHANNEL).await?;
    Ok(l)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn payloads_round_trip_and_our_own_are_ignored() {
        assert_eq!(parse(&payload("a", true, false), "b"), Some((true, false)));
        assert_eq!(parse(&payload("a", false, true), "b"), Some((false, true)));
        assert_eq!(parse(&payload("a", true, true), "b"), Some((true, true)));
        assert_eq!(parse(&payload("a", true, true), "a"), None);
        assert_eq!(parse("garbage", "a"), None);
    }
}
