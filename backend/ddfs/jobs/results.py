"""The contract of a job's result: every kind declares a Pydantic model of what it returns.

The runner validates a kind's result against its model before storing it (a result that does
not match is a bug in the kind and fails the job), the API serves results typed per kind and
publishes each model's JSON Schema, and the views in ``ddfs.pages.figures`` read typed results.

Units are schema fields, not prose: ``Field(..., json_schema_extra=unit("Hz"))`` puts
``"unit": "Hz"`` in the field's schema, where forms, tables and axis titles read it. ``""`` is a
dimensionless quantity; a field without a unit is not a quantity (a name, a flag, a count).
"""

from __future__ import annotations

from typing import Any

from pydantic import BaseModel, ConfigDict, ValidationError


def unit(symbol: str) -> dict[str, str]:
    """``json_schema_extra`` of a quantity: ``Field(1.0, json_schema_extra=unit("m/s"))``."""
    return {"unit": symbol}


def unit_of(model: type[BaseModel], field: str) -> str | None:
    """The unit a model declares for ``field`` (None when the field is not a quantity)."""
    extra = model.model_fields[field].json_schema_extra
    return extra.get("unit") if isinstance(extra, dict) else None


class ResultPart(BaseModel):
    """Base of the parts of a result: unknown keys are an error (the model is the contract)."""

    model_config = ConfigDict(extra="forbid")


class Provenance(ResultPart):
    """Added by the runner to every stored result: what produced it."""

    job_id: int
    kind: str
    rig_id: int | None
    rig_revision: int | None
    dataset_ids: list[int]
    code_version: str


class Result(ResultPart):
    """Base of every kind's result model.

    ``provenance`` and ``output_dataset_ids`` are written by the runner, not by the kind.
    """

    provenance: Provenance | None = None
    output_dataset_ids: list[int] | None = None


class ResultInvalid(Exception):
    """A kind returned a result its own model rejects: a bug in the kind, never stored."""


def validate_result(model: type[Result], kind: str, result: dict[str, Any] | BaseModel) -> Result:
    """``result`` as an instance of ``model``.

    Raises
    ------
    ResultInvalid
        Naming each field that does not match (``axes.y1.F_C: Input should be a valid number``).
    """
    if isinstance(result, BaseModel):
        result = result.model_dump(mode="json")
    try:
        return model.model_validate(result)
    except ValidationError as exc:
        problems = "; ".join(f"{'.'.join(str(p) for p in e['loc']) or 'result'}: {e['msg']}" for e in exc.errors()[:5])
        more = f" (and {exc.error_count() - 5} more)" if exc.error_count() > 5 else ""
        raise ResultInvalid(f"the {kind} job returned a result that does not match its model {model.__name__}: {problems}{more}") from None
