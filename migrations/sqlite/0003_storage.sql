-- Artifacts are stored as versioned objects: the row names the object that
-- holds its bytes, so a replace switches the row to a complete new object in
-- one transaction (the old one is deleted after the commit). Rows written
-- before name the unversioned place they were stored at.
ALTER TABLE artifacts ADD COLUMN object_key TEXT;
UPDATE artifacts SET object_key = 'jobs/' || job_id || '/' || name;
