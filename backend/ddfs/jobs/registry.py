"""The registry of job kinds.

A kind declares what it consumes (dataset kinds, whether it needs a rig), its parameters as a
Pydantic model (validated at submission, its JSON Schema drives the dashboard's forms) and
the function that does the work. Kinds live in ``ddfs.jobs.kinds``, one module each.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, Callable

from pydantic import BaseModel, ConfigDict


class Params(BaseModel):
    """Base of every kind's parameters: unknown fields are an error, not silently ignored."""

    model_config = ConfigDict(extra="forbid", allow_inf_nan=False)


@dataclass(frozen=True)
class JobKind:
    name: str
    title: str
    description: str
    params: type[Params]
    run: Callable[..., Any]
    input_kinds: tuple[str, ...] = ()
    needs_rig: bool = False
    min_datasets: int = 0
    max_datasets: int | None = None
    # Name of a params field listing earlier job ids whose results this kind reads
    # (model updating from modal_extract results); the runner loads them into the context.
    job_inputs: str | None = None
    # Name of a params field listing further revisions of the job's rig to load (comparisons
    # of a model before and after updating); the runner puts them in ``ctx.rig_revisions``.
    rig_revisions: str | None = None

    def to_dict(self) -> dict[str, Any]:
        return {
            "name": self.name,
            "title": self.title,
            "description": self.description,
            "input_kinds": list(self.input_kinds),
            "needs_rig": self.needs_rig,
            "min_datasets": self.min_datasets,
            "max_datasets": self.max_datasets,
            "params_schema": self.params.model_json_schema(),
        }


REGISTRY: dict[str, JobKind] = {}


def register(kind: JobKind) -> JobKind:
    if kind.name in REGISTRY:
        raise ValueError(f"job kind {kind.name!r} is registered twice")
    REGISTRY[kind.name] = kind
    return kind


def kinds() -> dict[str, JobKind]:
    """All kinds, after importing the modules that register them.

    ``DDFS_JOB_PLUGINS`` names further modules (comma-separated) that register a lab's own
    kinds; the server and every worker import them the same way.
    """
    import importlib
    import os

    from ddfs.jobs import kinds as _  # noqa: F401  (registration happens on import)

    for module in filter(None, (m.strip() for m in os.environ.get("DDFS_JOB_PLUGINS", "").split(","))):
        importlib.import_module(module)
    return REGISTRY
