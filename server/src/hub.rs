//! In-process wake-ups: long-polling claims wait for the queue to change,
//! SSE streams for new events. Watch channels carry a counter, so a waiter
//! that was busy when a change happened still sees it (nothing is missed).

use tokio::sync::watch;

#[derive(Debug)]
pub struct Hub {
    queue: watch::Sender<u64>,
    events: watch::Sender<u64>,
}

impl Default for Hub {
    fn default() -> Self {
        Hub {
            queue: watch::channel(0).0,
            events: watch::channel(0).0,
        }
    }
}

impl Hub {
    /// A job became claimable (submitted or put back).
    pub fn queue_changed(&self) {
        self.queue.send_modify(|n| *n = n.wrapping_add(1));
    }

    /// Some job got a new event.
    pub fn events_changed(&self) {
        self.events.send_modify(|n| *n = n.wrapping_add(1));
    }

    pub fn watch_queue(&self) -> watch::Receiver<u64> {
        self.queue.subscribe()
    }

    pub fn watch_events(&self) -> watch::Receiver<u64> {
        self.events.subscribe()
    }
}
