//! The per-job token bucket of worker log lines: `per_minute` lines a
//! minute, at most `per_minute` at once. Lines beyond it are dropped and
//! counted; the count is written as one notice line (which takes a token)
//! as soon as a token is free, so a flood costs one line per heartbeat.
//! Pure arithmetic: the bucket itself is stored on the job's row, so it
//! holds across restarts and servers.

/// The bucket as stored: tokens left at `at_ms`; `None` is a full bucket.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Bucket {
    pub tokens: f64,
    pub at_ms: i64,
}

/// What one heartbeat's lines may write.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Admission {
    /// The first this many lines are written.
    pub admitted: usize,
    /// Write a notice after them: this many lines were dropped (earlier
    /// heartbeats' pending ones included).
    pub notice: Option<u64>,
    /// Dropped lines not yet told (no token was left for the notice).
    pub pending: u64,
    /// The bucket after this heartbeat.
    pub bucket: Bucket,
}

/// The bucket's tokens at `now_ms`, refilled at `per_minute` a minute.
pub fn refill(bucket: Option<Bucket>, now_ms: i64, per_minute: u32) -> f64 {
    let cap = f64::from(per_minute);
    match bucket {
        None => cap,
        Some(b) => {
            let elapsed_min = (now_ms - b.at_ms).max(0) as f64 / 60_000.0;
            (b.tokens + elapsed_min * cap).clamp(0.0, cap)
        }
    }
}

/// Admits `lines` new lines at `now_ms` with `pending` dropped lines not
/// yet told.
pub fn admit(
    bucket: Option<Bucket>,
    now_ms: i64,
    per_minute: u32,
    lines: usize,
    pending: u64,
) -> Admission {
    let tokens = refill(bucket, now_ms, per_minute);
    let free = tokens.floor() as usize;
    let done = |admitted: usize, notice: Option<u64>, pending: u64| {
        let spent = admitted + usize::from(notice.is_some());
        Admission {
            admitted,
            notice,
            pending,
            bucket: Bucket {
                tokens: tokens - spent as f64,
                at_ms: now_ms,
            },
        }
    };
    if pending == 0 && lines <= free {
        return done(lines, None, 0);
    }
    if free == 0 {
        return done(0, None, pending + lines as u64);
    }
    // Some lines drop (now or before): one token goes to the notice.
    let admitted = lines.min(free - 1);
    done(admitted, Some(pending + (lines - admitted) as u64), 0)
}

/// The notice line for `dropped` lines.
pub fn notice(dropped: u64, per_minute: u32) -> String {
    format!(
        "{dropped} worker log line{} dropped: a job may log at most {per_minute} lines a minute \
         (--log-lines-per-minute)",
        if dropped == 1 { "" } else { "s" }
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_full_bucket_admits_its_size_then_drops_and_tells_once() {
        let a = admit(None, 0, 10, 4, 0);
        assert_eq!((a.admitted, a.notice, a.pending), (4, None, 0));
        assert_eq!(a.bucket.tokens, 6.0);
        // 100 more at the same instant: 5 lines and the notice for 95.
        let b = admit(Some(a.bucket), 0, 10, 100, 0);
        assert_eq!((b.admitted, b.notice, b.pending), (5, Some(95), 0));
        assert_eq!(b.bucket.tokens, 0.0);
        // Empty: everything is pending, nothing written.
        let c = admit(Some(b.bucket), 1000, 10, 7, 0);
        assert_eq!((c.admitted, c.notice, c.pending), (0, None, 7));
        // 30 s later: 5 tokens; the notice tells the 7 earlier and 6 new drops.
        let d = admit(Some(c.bucket), 31_000, 10, 10, c.pending);
        assert_eq!((d.admitted, d.notice, d.pending), (4, Some(13), 0));
    }

    #[test]
    fn the_bucket_refills_to_its_size_and_no_further() {
        let b = Bucket {
            tokens: 0.0,
            at_ms: 0,
        };
        assert_eq!(refill(Some(b), 6_000, 60), 6.0);
        assert_eq!(refill(Some(b), 3_600_000, 60), 60.0);
        // A clock going backwards refills nothing.
        assert_eq!(refill(Some(b), -5_000, 60), 0.0);
        // Pending drops alone are told when a token is free.
        let a = admit(Some(b), 60_000, 60, 0, 3);
        assert_eq!((a.admitted, a.notice, a.pending), (0, Some(3), 0));
        assert_eq!(notice(1, 60).split_whitespace().next(), Some("1"));
    }
}
