-- imitate store, schema version 2: the versions a job ran with (JSON {"imitate", "mujoco", "numpy",
-- "python"}), set when a worker (or a foreground run) starts or resumes it.

ALTER TABLE jobs ADD COLUMN versions TEXT;
