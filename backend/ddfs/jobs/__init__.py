"""Analyses as durable jobs: the registry of job kinds, the runner, and the two engines
(in-process pool on the embedded default, procrastinate workers on PostgreSQL)."""
