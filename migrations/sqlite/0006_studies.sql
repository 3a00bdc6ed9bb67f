-- aerosph schema: comfort studies (issue 18). New tables and one added
-- nullable column, so older databases keep working (their jobs belong to
-- no study).

-- A study: one job per wind direction, then the comfort aggregation.
-- `request` is the normalised request (directions, climate, criteria,
-- pedestrian height, areas, the scenario template) as JSON. While
-- `aggregating`, the server that runs the aggregation holds it until
-- `aggregation_expires_at` (renewed while it runs); one that lapses (a
-- crashed server) is taken up again by any server.
CREATE TABLE studies (
    id                     TEXT PRIMARY KEY,
    model_id               TEXT NOT NULL REFERENCES models (id),
    name                   TEXT,
    state                  TEXT NOT NULL
                           CHECK (state IN ('queued', 'running', 'aggregating', 'succeeded', 'failed', 'cancelled')),
    request                TEXT NOT NULL,
    created_at             BIGINT NOT NULL,
    started_at             BIGINT,
    finished_at            BIGINT,
    updated_at             BIGINT NOT NULL,
    aggregation_token      TEXT,
    aggregation_expires_at BIGINT,
    aggregation_attempts   INTEGER NOT NULL DEFAULT 0,
    error                  TEXT,
    report                 TEXT,
    warnings               TEXT
);
CREATE INDEX studies_state_id ON studies (state, id);

ALTER TABLE jobs ADD COLUMN study_id TEXT REFERENCES studies (id);
-- Which of the study's directions the job computes (index into its list).
ALTER TABLE jobs ADD COLUMN study_direction INTEGER;
CREATE INDEX jobs_study_id ON jobs (study_id, id);

-- The aggregation's outputs, stored like job artifacts
-- (object `studies/<id>/<name>@<version>`).
CREATE TABLE study_artifacts (
    study_id     TEXT NOT NULL REFERENCES studies (id),
    name         TEXT NOT NULL,
    bytes        BIGINT NOT NULL,
    sha256       TEXT NOT NULL,
    content_type TEXT NOT NULL,
    created_at   BIGINT NOT NULL,
    object_key   TEXT NOT NULL,
    PRIMARY KEY (study_id, name)
);

-- The study's SSE events: its states, its jobs' state changes and
-- progress, artifacts and log lines; numbered like job events.
CREATE TABLE study_events (
    id         INTEGER PRIMARY KEY,
    study_id   TEXT NOT NULL REFERENCES studies (id),
    kind       TEXT NOT NULL CHECK (kind IN ('state', 'progress', 'job', 'artifact', 'log')),
    data       TEXT NOT NULL,
    created_at BIGINT NOT NULL
);
CREATE INDEX study_events_study_id ON study_events (study_id, id);

-- Climates fitted from an uploaded EPW or hourly CSV file (POST
-- /v1/climates); a study names one by id. Only the fit is kept.
CREATE TABLE climates (
    id         TEXT PRIMARY KEY,
    source     TEXT NOT NULL CHECK (source IN ('epw', 'csv')),
    climate    TEXT NOT NULL,
    warnings   TEXT NOT NULL,
    records    BIGINT NOT NULL,
    created_at BIGINT NOT NULL
);
