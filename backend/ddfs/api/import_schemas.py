"""Schemas of the import API: the proposal for a file (the import step's preview) and import
recipes."""

from __future__ import annotations

from datetime import datetime
from typing import Any

from pydantic import BaseModel, ConfigDict, Field


class ProposedColumn(BaseModel):
    name: str = Field(description="The channel it becomes.")
    unit: str = Field(description="Its SI unit.")
    source: str = Field(description="The column as the file names it.")


class ImportProblem(BaseModel):
    title: str
    detail: str = Field(description="Names the line and column, or the setting, at fault.")
    status: int


class ImportProposal(BaseModel):
    """What an upload with these settings would make of the file, from its first bytes."""

    format: str
    format_title: str
    kind: str | None = Field(description="The kind asked for, or the one proposed; null when none fits.")
    kind_reason: str = Field(description="Why that kind: 'chosen', or what in the file proposes it.")
    settings: dict[str, Any] = Field(description="Every import setting that decides this import (see the upload's settings field).")
    detected: list[str] = Field(description="The settings detected from the file.")
    given: list[str] = Field(description="The settings given in the request.")
    lines: list[str] = Field(description="The first lines of a text file, as text.")
    skip_lines: int | None = None
    header_line: int | None = Field(None, description="1-based line number of the header, if any.")
    data_line: int | None = Field(None, description="1-based line number of the first data row.")
    columns: list[ProposedColumn] = Field(description="The stored channels, in order.")
    rows: list[list[float | str | None]] = Field(description="Their first values (SI), one list per row.")
    rows_text: list[list[str]] = Field(description="The same values as the pages show them.")
    sample_rate: float | None = Field(None, description="Hz, when the rows are a uniformly sampled record.")
    warnings: list[str]
    problem: ImportProblem | None = Field(None, description="Why these settings give no dataset of the kind (then no rows).")
    complete: bool = Field(description="Whether the bytes sent were the whole file.")
    choices: dict[str, list[str]] = Field(default_factory=dict, description=(
        "The values a setting can take that the file names, to choose from: a TDMS file's groups ({\"group\": [...]})."))
    recipe: dict[str, Any] | None = Field(None, description="The recipe applied (id, name, revision), if one was named.")


class RecipeCreate(BaseModel):
    model_config = ConfigDict(extra="forbid")
    name: str = Field(min_length=1, max_length=200)
    description: str = ""
    kind: str | None = Field(None, description="The dataset kind its files are (GET /datasets/kinds), if one.")
    settings: dict[str, Any] = Field(description="The import settings it gives (those of POST /datasets/proposal); "
                                     "the others are detected from each file.")
    note: str = ""


class RecipePatch(BaseModel):
    model_config = ConfigDict(extra="forbid")
    name: str | None = Field(None, min_length=1, max_length=200)
    description: str | None = None
    kind: str | None = None
    settings: dict[str, Any] | None = Field(None, description="The whole new set of settings: a new revision when they differ.")
    note: str = Field("", description="Why the settings changed; stored with the new revision.")


class RecipeOut(BaseModel):
    id: int
    name: str
    description: str
    kind: str | None
    revision: int
    settings: dict[str, Any]
    created_at: datetime
    updated_at: datetime


class RecipeRevisionOut(BaseModel):
    revision: int
    settings: dict[str, Any]
    note: str
    created_at: datetime
