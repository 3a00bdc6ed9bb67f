-- aerosph schema v2: estimates and upload warnings (issue 21). Only added
-- columns and a new table, so databases of v1 keep working: their models
-- get their warnings computed from the stored statistics, their jobs have
-- no estimate (null).

-- JSON list of {code, message}; null on models stored before v2.
ALTER TABLE models ADD COLUMN warnings TEXT;
CREATE INDEX models_sha256_units ON models (sha256, units);

-- JSON `Estimate` as the job was submitted; null on jobs from before v2.
ALTER TABLE jobs ADD COLUMN estimate TEXT;

-- What each backend of a worker can hold and how fast it last ran, as the
-- worker reports it in claims, heartbeats and completions.
CREATE TABLE worker_backends (
    worker_id            TEXT NOT NULL,
    backend              TEXT NOT NULL CHECK (backend IN ('cuda', 'cpu')),
    memory_bytes         BIGINT,
    particle_steps_per_s DOUBLE PRECISION,
    rate_particles       BIGINT,
    rate_at              BIGINT,
    PRIMARY KEY (worker_id, backend)
);
