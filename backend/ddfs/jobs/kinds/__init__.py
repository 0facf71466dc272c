"""Job kinds, one module each; importing this package registers them all."""

from ddfs.jobs.kinds import modal_analysis  # noqa: F401
