-- aerosph schema: checkpoints (issue 20). A new table only, so older
-- databases keep working (their jobs have no checkpoint and start at t = 0).

-- The latest checkpoint a job's worker uploaded: the artifact's name and
-- the simulated time and step it resumes at, from the upload's
-- X-Checkpoint-Sim-Time-S / X-Checkpoint-Step headers. A re-claim answers
-- with it as `resume` while the artifact exists.
CREATE TABLE checkpoints (
    job_id     TEXT NOT NULL PRIMARY KEY REFERENCES jobs (id),
    artifact   TEXT NOT NULL,
    sim_time_s DOUBLE PRECISION NOT NULL,
    step       BIGINT NOT NULL,
    updated_at BIGINT NOT NULL
);
