-- imitate store, schema version 3: the Pareto method's first front per generation (JSON list of
-- {"index", "similarity", "balance", "stands", "chosen"}; engine.pareto.front_json), NULL for other methods.

ALTER TABLE generations ADD COLUMN front TEXT;
