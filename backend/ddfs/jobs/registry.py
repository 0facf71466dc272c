"""The registry of job kinds.

A kind is one declaration: what it consumes (dataset kinds, whether it needs a rig), its
parameters as a Pydantic model (validated at submission; its JSON Schema drives the
dashboard's forms), its result as a Pydantic model (validated by the runner before storing;
served typed by the API), the function that does the work, and its views: modules of
``ddfs.pages.figures`` that turn the typed result into figures and tables. Kinds live in
``ddfs.jobs.kinds``, one module each (CONTRIBUTING.md, "Adding a job kind").
"""

from __future__ import annotations

import importlib
from dataclasses import dataclass
from typing import Any, Callable

from pydantic import BaseModel, ConfigDict, ValidationError

from ddfs.jobs.results import Result
from ddfs.settings import get_settings


class Params(BaseModel):
    """Base of every kind's parameters: unknown fields are an error, not silently ignored."""

    model_config = ConfigDict(extra="forbid", allow_inf_nan=False)


@dataclass(frozen=True)
class JobKind:
    """One analysis.

    ``views`` name modules of ``ddfs.pages.figures`` (``"friction_fit"``), or a dotted module
    path for a lab's own view (``"mylab.views.thing"``); each module has
    ``build(job) -> Views``. They are named, not imported, because the pages sit above the jobs
    in the one-way architecture; ``tests/jobs/test_kind_declarations.py`` resolves every name.
    """

    name: str
    title: str
    description: str
    params: type[Params]
    result: type[Result]
    run: Callable[..., Any]
    views: tuple[str, ...]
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
    # The input datasets are the measured side of a comparison with the model: one that a job
    # made (a simulation, an FRF estimate: a job anywhere in its lineage), or that a job named
    # by ``job_inputs`` read, is refused at submission with the dataset and the job named.
    measured_inputs: bool = False

    def defaults(self) -> dict[str, Any] | None:
        """The parameters a job of this kind runs with when none is given (the JSON Schema
        leaves out defaults made by a factory, e.g. modal_compare's ``extract``); None when the
        kind has required parameters."""
        try:
            return self.params().model_dump(mode="json")
        except ValidationError:
            return None

    def to_dict(self) -> dict[str, Any]:
        return {
            "name": self.name,
            "title": self.title,
            "description": self.description,
            "input_kinds": list(self.input_kinds),
            "needs_rig": self.needs_rig,
            "min_datasets": self.min_datasets,
            "max_datasets": self.max_datasets,
            "measured_inputs": self.measured_inputs,
            "params_schema": self.params.model_json_schema(),
            "params_defaults": self.defaults(),
            "result_schema": self.result.model_json_schema(),
            "views": list(self.views),
        }


REGISTRY: dict[str, JobKind] = {}


def register(kind: JobKind) -> JobKind:
    if kind.name in REGISTRY:
        raise ValueError(f"job kind {kind.name!r} is registered twice")
    if not (isinstance(kind.result, type) and issubclass(kind.result, Result)):
        raise TypeError(f"job kind {kind.name!r}: result must be a subclass of ddfs.jobs.results.Result")
    if not kind.views:
        raise ValueError(f"job kind {kind.name!r} declares no view (at least one module of ddfs.pages.figures)")
    REGISTRY[kind.name] = kind
    return kind


def kinds() -> dict[str, JobKind]:
    """All kinds, after importing the modules that register them.

    The setting ``job_plugins`` (``DDFS_JOB_PLUGINS``) names further modules (comma-separated)
    that register a lab's own kinds; the server and every worker import them the same way.
    """
    from ddfs.jobs import kinds as _  # noqa: F401  (registration happens on import; ddfs.jobs.kinds imports this module)

    for module in get_settings().job_plugin_modules:
        importlib.import_module(module)
    return REGISTRY
