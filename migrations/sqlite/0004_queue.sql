-- aerosph schema v4: queue limits and retention (issue 20). Only added
-- columns, so databases of v1–v3 keep working. Plain SQL, the same on
-- SQLite and Postgres.

-- Clean hand-backs by a worker (release); bounded by the server's
-- `--max-releases`, so a misbehaving worker cannot loop a job forever.
ALTER TABLE jobs ADD COLUMN releases INTEGER NOT NULL DEFAULT 0;

-- The per-job token bucket of worker log lines (`--log-lines-per-minute`):
-- tokens left and when they were counted (null: a full bucket), and the
-- lines dropped since the last notice.
ALTER TABLE jobs ADD COLUMN log_tokens DOUBLE PRECISION;
ALTER TABLE jobs ADD COLUMN log_tokens_at BIGINT;
ALTER TABLE jobs ADD COLUMN log_dropped BIGINT NOT NULL DEFAULT 0;

-- When retention (`--retention-days`) deleted the finished job's
-- artifacts and its progress, artifact and log events; null while kept.
ALTER TABLE jobs ADD COLUMN outputs_expired_at BIGINT;
CREATE INDEX jobs_finished ON jobs (state, finished_at);
