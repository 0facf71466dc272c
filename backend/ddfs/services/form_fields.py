"""The text fields of an upload form and of ``ddfs import`` (``meta``, ``tags``), parsed and
checked before any file is read, so that a bad one is a 422 naming the field."""

from __future__ import annotations

import json
from typing import Any, Sequence

from ddfs.ingest import KINDS
from ddfs.ingest.limits import DEFAULT_LIMITS, check_json_depth
from ddfs.services.errors import Invalid


def check_kind(kind: str) -> None:
    """A 422 unless ``kind`` is one of the dataset kinds (an upload's, a recipe's)."""
    if kind not in KINDS:
        raise Invalid(f"unknown dataset kind {kind!r}; the kinds are: {', '.join(sorted(KINDS))}")


def json_field(raw: str | None, *, what: str, max_depth: int = DEFAULT_LIMITS.max_json_depth) -> Any:
    """The JSON value of the text field ``what`` (its depth checked first), or None when the
    field is not sent or blank; a 422 naming the field when it is not valid JSON."""
    if raw is None or raw.strip() == "":
        return None
    check_json_depth(raw, limit=max_depth, what=what)  # before json.loads, which recurses
    try:
        return json.loads(raw)
    except json.JSONDecodeError as exc:
        raise Invalid(f"{what} must be a JSON object; it is not valid JSON ({exc.msg} at character {exc.pos})") from None


def parse_meta(raw: str | None, *, max_depth: int = DEFAULT_LIMITS.max_json_depth) -> dict[str, Any]:
    meta = json_field(raw, what="meta", max_depth=max_depth)
    if meta is None:
        return {}
    if not isinstance(meta, dict):
        raise Invalid(f"meta must be a JSON object, got {type(meta).__name__}")
    return meta


def parse_tags(raw: str | Sequence[str] | None) -> list[str]:
    """Tags as a JSON list, or comma separated."""
    if raw is None:
        return []
    if isinstance(raw, str):
        text = raw.strip()
        if text.startswith("["):
            try:
                values = json.loads(text)
            except json.JSONDecodeError:
                raise Invalid("tags must be a JSON list of strings or a comma-separated string") from None
        else:
            values = text.split(",")
    else:
        values = list(raw)
    if not isinstance(values, list) or not all(isinstance(v, str) for v in values):
        raise Invalid("every tag must be a string")
    tags = sorted({v.strip() for v in values if v.strip()})
    too_long = [t for t in tags if len(t) > 100]
    if too_long:
        raise Invalid(f"tags are limited to 100 characters: {too_long[0][:40]}...")
    return tags
