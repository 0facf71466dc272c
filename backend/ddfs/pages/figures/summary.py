"""A view of any result: its plain fields as a table of quantity, value and unit (units from
the result model), and each list of flat records as a table of its own. Kinds with a drawing
of their own use it for the fields the drawing does not show."""

from __future__ import annotations

from typing import Any, Iterable

from pydantic import BaseModel

from ddfs.jobs.results import Result, unit_of
from ddfs.pages.figures.numbers import table_cell
from ddfs.pages.figures.spec import Column, Table, ViewJob, Views, column

# Written by the runner on every result; shown on the job page's facts, not as a result.
RUNNER_FIELDS = ("provenance", "output_dataset_ids")
#: Significant digits of a plain field's value.
VALUE_DIGITS = 6


def _scalar(value: Any) -> bool:
    return value is None or isinstance(value, (str, int, float, bool))


def fields_table(model: BaseModel, *, id: str, title: str, skip: Iterable[str] = ()) -> Table | None:
    """The scalar fields (and short lists of scalars) of ``model``: quantity, value, unit."""
    rows = []
    for name in type(model).model_fields:
        value = getattr(model, name)
        if name in skip or name in RUNNER_FIELDS:
            continue
        if isinstance(value, (list, tuple)) and len(value) <= 12 and all(_scalar(v) for v in value):
            value = table_cell(list(value), digits=VALUE_DIGITS)
        elif not _scalar(value):
            continue
        rows.append({"quantity": name, "value": value, "unit": unit_of(type(model), name)})
    if not rows:
        return None
    return Table(id=id, title=title, columns=[Column(key="quantity", label="Quantity"), Column(key="value", label="Value", digits=VALUE_DIGITS),
                                              Column(key="unit", label="Unit")], rows=rows)


def records_table(records: list[BaseModel], *, id: str, title: str, skip: Iterable[str] = ()) -> Table | None:
    """A list of records of one model as a table, one column per scalar field (with its unit)."""
    if not records:
        return None
    model = type(records[0])
    keys = [k for k in model.model_fields if k not in skip and all(_scalar(getattr(r, k)) for r in records)]
    return Table(id=id, title=title, columns=[column(k, model=model) for k in keys],
                 rows=[{k: getattr(r, k) for k in keys} for r in records])


def build(job: ViewJob, *, skip: Iterable[str] = ()) -> Views:
    result: Result = job.result
    skip = set(skip)
    tables = [t for t in [fields_table(result, id="summary", title="Result", skip=skip)] if t]
    for name in type(result).model_fields:
        value = getattr(result, name)
        if name in skip or name in RUNNER_FIELDS or not isinstance(value, list) or not value or not isinstance(value[0], BaseModel):
            continue
        table = records_table(value, id=name, title=name.replace("_", " "))
        if table:
            tables.append(table)
    return Views(tables=tables)
