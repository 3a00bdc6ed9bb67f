//! Wake-ups: long-polling claims wait for the queue to change, SSE streams
//! for new events. Watch channels carry a counter, so a waiter that was busy
//! when a change happened still sees it (nothing is missed).
//!
//! This server's own changes also go to the `outbox`, which `fanout`
//! forwards to the other servers sharing a Postgres database; their changes
//! arrive through [`Hub::wake`], which does not forward them again.

use tokio::sync::watch;

/// How many changes of each kind this server made (what `fanout` forwards).
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct Changes {
    pub queue: u64,
    pub events: u64,
}

#[derive(Debug)]
pub struct Hub {
    queue: watch::Sender<u64>,
    events: watch::Sender<u64>,
    outbox: watch::Sender<Changes>,
}

impl Default for Hub {
    fn default() -> Self {
        Hub {
            queue: watch::channel(0).0,
            events: watch::channel(0).0,
            outbox: watch::channel(Changes::default()).0,
        }
    }
}

fn bump(tx: &watch::Sender<u64>) {
    tx.send_modify(|n| *n = n.wrapping_add(1));
}

impl Hub {
    /// A job became claimable (submitted or put back).
    pub fn queue_changed(&self) {
        bump(&self.queue);
        self.outbox
            .send_modify(|c| c.queue = c.queue.wrapping_add(1));
    }

    /// Some job got a new event.
    pub fn events_changed(&self) {
        bump(&self.events);
        self.outbox
            .send_modify(|c| c.events = c.events.wrapping_add(1));
    }

    /// Another server changed the queue or events (or we may have missed
    /// that it did): wake the local waiters, forward nothing.
    pub fn wake(&self, queue: bool, events: bool) {
        if queue {
            bump(&self.queue);
        }
        if events {
            bump(&self.events);
        }
    }

    pub fn watch_queue(&self) -> watch::Receiver<u64> {
        self.queue.subscribe()
    }

    pub fn watch_events(&self) -> watch::Receiver<u64> {
        self.events.subscribe()
    }

    /// This server's own changes, for forwarding.
    pub fn watch_outbox(&self) -> watch::Receiver<Changes> {
        self.outbox.subscribe()
    }
}
