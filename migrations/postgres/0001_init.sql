-- aerosph schema v1 on Postgres: the same tables, columns, keys and checks
-- as migrations/sqlite/0001_init.sql (a test compares the two). Every
-- integer is BIGINT (the server reads them as i64); `job_events.id` is an
-- identity column where SQLite uses its rowid alias.

CREATE TABLE models (
    id                   TEXT PRIMARY KEY,
    name                 TEXT NOT NULL,
    units                TEXT NOT NULL,
    format               TEXT NOT NULL,
    triangles            BIGINT NOT NULL,
    degenerate_triangles BIGINT NOT NULL,
    bbox_min_x           DOUBLE PRECISION NOT NULL,
    bbox_min_y           DOUBLE PRECISION NOT NULL,
    bbox_min_z           DOUBLE PRECISION NOT NULL,
    bbox_max_x           DOUBLE PRECISION NOT NULL,
    bbox_max_y           DOUBLE PRECISION NOT NULL,
    bbox_max_z           DOUBLE PRECISION NOT NULL,
    sha256               TEXT NOT NULL,
    bytes                BIGINT NOT NULL,
    watertight           BOOLEAN NOT NULL,
    open_edges           BIGINT NOT NULL,
    volume_m3            DOUBLE PRECISION,
    created_at           BIGINT NOT NULL,
    -- Deleted models keep their row so finished jobs still name them.
    deleted_at           BIGINT
);
CREATE INDEX models_sha256 ON models (sha256);

CREATE TABLE jobs (
    id               TEXT PRIMARY KEY,
    model_id         TEXT NOT NULL REFERENCES models (id),
    state            TEXT NOT NULL
                     CHECK (state IN ('queued', 'running', 'succeeded', 'failed', 'cancelled')),
    scenario         TEXT NOT NULL,
    backend          TEXT NOT NULL CHECK (backend IN ('auto', 'cuda', 'cpu')),
    created_at       BIGINT NOT NULL,
    started_at       BIGINT,
    finished_at      BIGINT,
    updated_at       BIGINT NOT NULL,
    attempts         BIGINT NOT NULL DEFAULT 0,
    max_attempts     BIGINT NOT NULL,
    worker_id        TEXT,
    lease_token      TEXT,
    lease_expires_at BIGINT,
    cancel_requested BOOLEAN NOT NULL DEFAULT FALSE,
    progress         TEXT,
    error            TEXT,
    summary          TEXT
);
CREATE INDEX jobs_state_id ON jobs (state, id);
CREATE INDEX jobs_model_id ON jobs (model_id, id);
CREATE INDEX jobs_lease ON jobs (state, lease_expires_at);

CREATE TABLE artifacts (
    job_id       TEXT NOT NULL REFERENCES jobs (id),
    name         TEXT NOT NULL,
    bytes        BIGINT NOT NULL,
    sha256       TEXT NOT NULL,
    content_type TEXT NOT NULL,
    created_at   BIGINT NOT NULL,
    PRIMARY KEY (job_id, name)
);

CREATE TABLE job_events (
    id         BIGINT GENERATED ALWAYS AS IDENTITY PRIMARY KEY,
    job_id     TEXT NOT NULL REFERENCES jobs (id),
    kind       TEXT NOT NULL CHECK (kind IN ('state', 'progress', 'artifact', 'log')),
    data       TEXT NOT NULL,
    created_at BIGINT NOT NULL
);
CREATE INDEX job_events_job_id ON job_events (job_id, id);

CREATE TABLE workers (
    id           TEXT PRIMARY KEY,
    backends     TEXT NOT NULL,
    device       TEXT,
    last_seen_at BIGINT NOT NULL
);
