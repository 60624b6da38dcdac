"""Running agents on seeded episodes and reporting them: the runner and its executors
(resumable JSON-lines records), the paper's experiments, metrics, tables and figures."""
