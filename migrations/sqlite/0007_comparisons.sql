-- aerosph schema: device comparisons (issue 19). One new table, so older
-- databases keep working.

-- A comparison: one scenario run with its ventilation devices and the
-- same scenario with `devices: []`, two ordinary jobs created with it in
-- one transaction. Its state and answer are computed on read from the two
-- jobs (their states and summaries), so nothing here changes after the
-- insert.
CREATE TABLE comparisons (
    id             TEXT PRIMARY KEY,
    model_id       TEXT NOT NULL REFERENCES models (id),
    name           TEXT,
    with_job_id    TEXT NOT NULL REFERENCES jobs (id),
    without_job_id TEXT NOT NULL REFERENCES jobs (id),
    created_at     BIGINT NOT NULL
);
CREATE INDEX comparisons_model_id ON comparisons (model_id, id);
