-- imitate store, schema version 1: jobs, per-generation records, population checkpoints, best
-- individuals and event logs. Times are Unix seconds (REAL). Arrays are BLOBs with dtype and shape.

CREATE TABLE jobs (
    id                INTEGER PRIMARY KEY AUTOINCREMENT,
    spec              TEXT    NOT NULL,                 -- the JobSpec as JSON
    experiment        TEXT    NOT NULL,
    method            TEXT    NOT NULL,
    label             TEXT    NOT NULL DEFAULT '',
    seed              INTEGER NOT NULL,
    total_generations INTEGER NOT NULL,
    status            TEXT    NOT NULL DEFAULT 'queued'
                      CHECK (status IN ('queued', 'running', 'paused', 'done', 'failed', 'cancelled', 'interrupted')),
    requested         TEXT    CHECK (requested IN ('pause', 'cancel')),  -- control request for the worker
    generation        INTEGER NOT NULL DEFAULT -1,      -- last committed generation
    population_every  INTEGER NOT NULL DEFAULT 10,      -- keep the population of every k-th generation (0: latest only)
    created_at        REAL    NOT NULL,
    started_at        REAL,
    finished_at       REAL,
    heartbeat_at      REAL,
    worker            TEXT,                             -- "host:pid" of the process running it
    error             TEXT,
    result            TEXT                              -- RunResult JSON when done
);
CREATE INDEX jobs_status ON jobs (status, id);

CREATE TABLE generations (
    job_id            INTEGER NOT NULL REFERENCES jobs (id) ON DELETE CASCADE,
    generation        INTEGER NOT NULL,
    phase             TEXT    NOT NULL,
    training          TEXT    NOT NULL,
    best_fitness      REAL    NOT NULL,
    mean_fitness      REAL    NOT NULL,
    std_fitness       REAL    NOT NULL,
    min_fitness       REAL    NOT NULL,
    train_concordance REAL,
    test_concordance  REAL,
    best_sse          REAL,
    stability         REAL,
    time_to_fall_s    REAL,
    wall_s            REAL    NOT NULL,
    committed_at      REAL    NOT NULL,
    PRIMARY KEY (job_id, generation)
);

CREATE TABLE populations (
    job_id            INTEGER NOT NULL REFERENCES jobs (id) ON DELETE CASCADE,
    generation        INTEGER NOT NULL,
    population        BLOB    NOT NULL,
    population_dtype  TEXT    NOT NULL,
    population_shape  TEXT    NOT NULL,                 -- JSON list
    fitness           BLOB    NOT NULL,
    fitness_dtype     TEXT    NOT NULL,
    fitness_shape     TEXT    NOT NULL,
    rng_state         TEXT    NOT NULL,                 -- JSON of the PCG64 state after breeding
    PRIMARY KEY (job_id, generation)
);

CREATE TABLE best (
    job_id            INTEGER NOT NULL REFERENCES jobs (id) ON DELETE CASCADE,
    generation        INTEGER NOT NULL,
    genome            BLOB    NOT NULL,
    genome_dtype      TEXT    NOT NULL,
    genome_shape      TEXT    NOT NULL,
    matrix            TEXT    NOT NULL,                 -- ConversionMatrix JSON
    fitness           REAL    NOT NULL,
    train_concordance REAL,
    test_concordance  REAL,
    time_to_fall_s    REAL,
    PRIMARY KEY (job_id, generation)
);

CREATE TABLE events (
    id                INTEGER PRIMARY KEY AUTOINCREMENT,
    job_id            INTEGER REFERENCES jobs (id) ON DELETE CASCADE,
    at                REAL    NOT NULL,
    level             TEXT    NOT NULL DEFAULT 'info' CHECK (level IN ('debug', 'info', 'warning', 'error')),
    message           TEXT    NOT NULL
);
CREATE INDEX events_job ON events (job_id, id);
