"""Generate :mod:`ddfs.client.models` from the server's OpenAPI document.

The client's typed models are written from the very schemas the server publishes (every
component of ``/openapi.json``: datasets, pages, jobs typed per kind, each kind's result with
its parts and units), so client and server cannot drift: ``tests/client/test_schemas.py``
generates the module from the current app and compares it with the one in the repository.
After a change to the API's schemas, regenerate it from a running server::

    .venv/bin/python -m ddfs.client.codegen http://127.0.0.1:8000/openapi.json -o backend/ddfs/client/models.py

or from a saved document (a path instead of the URL). The models accept fields they do not
know (a newer server's), so an older client keeps working; every quantity keeps its ``unit``
(``models.ExtractedModeOut.model_fields["frequency_hz"].json_schema_extra["unit"] == "Hz"``).
"""

from __future__ import annotations

import json
import keyword
import re
import sys
from typing import Any, Mapping

__all__ = ["generate", "class_name", "JOB_PREFIX"]

JOB_PREFIX = "JobOut_"
_UNREGISTERED = "unregistered"
_HEADER = '''"""Typed models of the DDFS Lab API, generated from its OpenAPI document by
:mod:`ddfs.client.codegen`: do not edit (regenerate it; tests/client/test_schemas.py says when).

``JobOut`` is one model per job kind, told apart by ``kind``; a kind this module does not know
(a lab's plugin, a newer server's) is read as ``JobOut_unregistered`` with an untyped result.
"""

# ruff: noqa: E501
from __future__ import annotations

from datetime import datetime
from typing import Annotated, Any, Literal, Union

from pydantic import BaseModel, ConfigDict, Discriminator, Field, Tag


class ApiModel(BaseModel):
    """Base of the generated models: a field the server adds later is kept, not refused."""

    model_config = ConfigDict(extra="allow", populate_by_name=True, protected_namespaces=())
'''


def class_name(component: str) -> str:
    """The Python name of a schema component (FastAPI's generic page names made readable)."""
    if component.startswith("Page_") and JOB_PREFIX in component:
        return "JobPage"
    m = re.fullmatch(r"Page_(\w+?)_", component)
    if m:
        return f"{m.group(1)}Page"
    name = re.sub(r"\W", "_", component)
    return name if name.isidentifier() and not keyword.iskeyword(name) else f"M_{name}"


def _ref(schema: Mapping[str, Any]) -> str:
    return schema["$ref"].rsplit("/", 1)[-1]


class _Writer:
    def __init__(self, components: Mapping[str, Any]):
        self.components = components
        self.job_kinds = sorted(c[len(JOB_PREFIX):] for c in components if c.startswith(JOB_PREFIX) and c != JOB_PREFIX + _UNREGISTERED)

    def annotation(self, s: Mapping[str, Any]) -> str:
        if "$ref" in s:
            return class_name(_ref(s))
        if "const" in s:
            return f"Literal[{s['const']!r}]"
        if "enum" in s:
            return "Literal[" + ", ".join(repr(v) for v in s["enum"]) + "]"
        for key in ("anyOf", "oneOf"):
            if key in s:
                refs = [_ref(o) for o in s[key] if "$ref" in o]
                if key == "oneOf" and refs and len(refs) == len(s[key]) and all(r.startswith(JOB_PREFIX) for r in refs):
                    return "JobOut"
                options = list(dict.fromkeys(self.annotation(o) for o in s[key]))
                if "None" in options:
                    options = [o for o in options if o != "None"] + ["None"]
                return " | ".join(options)
        kind = s.get("type")
        if kind == "string":
            return "datetime" if s.get("format") == "date-time" else "str"
        if kind == "integer":
            return "int"
        if kind == "number":
            return "float"
        if kind == "boolean":
            return "bool"
        if kind == "null":
            return "None"
        if kind == "array":
            if "prefixItems" in s:
                return "tuple[" + ", ".join(self.annotation(i) for i in s["prefixItems"]) + "]"
            return f"list[{self.annotation(s['items'])}]" if isinstance(s.get("items"), Mapping) and s["items"] else "list[Any]"
        if kind == "object":
            extra = s.get("additionalProperties")
            if isinstance(extra, Mapping) and extra:
                return f"dict[str, {self.annotation(extra)}]"
            return "dict[str, Any]"
        return "Any"

    def field(self, name: str, s: Mapping[str, Any], required: bool) -> str:
        annotation = self.annotation(s)
        args: list[str] = []
        if "default" in s:
            args.append(f"default={s['default']!r}")
        elif not required:
            args.append("default=None")
            if not annotation.endswith("None") and annotation != "Any":
                annotation = f"{annotation} | None"
        attr = name
        if not name.isidentifier() or keyword.iskeyword(name) or name.startswith("_") or name in ("model_config",):
            attr = re.sub(r"\W", "_", name).lstrip("_") + "_"
            args.append(f"alias={name!r}")
        if s.get("description"):
            args.append(f"description={s['description']!r}")
        if "unit" in s:
            args.append(f"json_schema_extra={{'unit': {s['unit']!r}}}")
        if not args or args == ["default=None"]:
            return f"    {attr}: {annotation}" + (" = None" if args else "")
        return f"    {attr}: {annotation} = Field({', '.join(args)})"

    def model(self, component: str) -> str:
        s = self.components[component]
        lines = [f"class {class_name(component)}(ApiModel):"]
        doc = s.get("description")
        if doc:
            plain = '"' not in doc and "\\" not in doc
            lines.append('    """' + doc.replace("\n", "\n    ") + '"""' if plain else f"    {doc!r}")
        props = s.get("properties") or {}
        required = set(s.get("required") or [])
        for name, prop in props.items():
            lines.append(self.field(name, prop, name in required))
        if len(lines) == 1 or (doc and len(lines) == 2):
            lines.append("    pass")
        return "\n".join(lines)

    def job_union(self) -> str:
        known = ", ".join(repr(k) for k in self.job_kinds)
        variants = ",\n    ".join(f"Annotated[{class_name(JOB_PREFIX + k)}, Tag({k!r})]" for k in self.job_kinds)
        return (f"JOB_KINDS = ({known},)\n\n\n"
                "def _job_tag(value: Any) -> str:\n"
                "    kind = value.get(\"kind\") if isinstance(value, dict) else getattr(value, \"kind\", None)\n"
                f"    return kind if kind in JOB_KINDS else {_UNREGISTERED!r}\n\n\n"
                "JobOut = Annotated[Union[\n"
                f"    {variants},\n    Annotated[{class_name(JOB_PREFIX + _UNREGISTERED)}, Tag({_UNREGISTERED!r})],\n"
                "], Discriminator(_job_tag)]\n"
                "\"\"\"A job as the API sends it: ``result`` is typed by its kind's result model.\"\"\"\n\n"
                "RESULT_MODELS: dict[str, type[ApiModel]] = {\n"
                + "".join(f"    {k!r}: {self.result_model(k)},\n" for k in self.job_kinds if self.result_model(k)) + "}\n"
                "\"\"\"The result model of each job kind.\"\"\"\n")

    def result_model(self, kind: str) -> str | None:
        prop = (self.components[JOB_PREFIX + kind].get("properties") or {}).get("result") or {}
        refs = [_ref(o) for o in prop.get("anyOf", [prop]) if "$ref" in o]
        return class_name(refs[0]) if refs else None


def generate(openapi: Mapping[str, Any]) -> str:
    """The source of :mod:`ddfs.client.models` for an OpenAPI document."""
    components = dict(sorted((openapi.get("components") or {}).get("schemas", {}).items()))
    writer = _Writer(components)
    parts = [_HEADER, f"API_VERSION = {openapi.get('info', {}).get('version', '')!r}\n"]
    for component in components:
        parts.append(writer.model(component) + "\n")
    if writer.job_kinds:
        parts.append(writer.job_union())
    names = [class_name(c) for c in components]
    parts.append("for _model in (" + ", ".join(names) + ("," if len(names) == 1 else "") + "):\n    _model.model_rebuild()\n")
    return "\n\n".join(parts)


def main(argv: list[str] | None = None) -> int:
    import argparse

    parser = argparse.ArgumentParser(prog="python -m ddfs.client.codegen", description="Write ddfs.client.models from an OpenAPI document.")
    parser.add_argument("source", help="the document's URL (a server's /openapi.json) or path")
    parser.add_argument("-o", "--output", help="the module to write (standard output when omitted)")
    args = parser.parse_args(argv)
    source = args.source
    if source.startswith(("http://", "https://")):
        import httpx

        doc = httpx.get(source, timeout=60).raise_for_status().json()
    else:
        with open(source, encoding="utf-8") as fh:
            doc = json.load(fh)
    text = generate(doc)
    if args.output:
        with open(args.output, "w", encoding="utf-8") as fh:
            fh.write(text)
    else:
        sys.stdout.write(text)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
