"""The one exception type of the ingest layer.

Every problem with an uploaded file (its format, its content, the metadata sent with it)
is raised as :class:`IngestError`, which carries the HTTP status and a problem title/detail
pair that the API maps verbatim onto an ``application/problem+json`` response. Library
exceptions from npTDMS, pyuff, scipy and h5py are wrapped into it, naming the format, so
bad input never reaches the caller as an uncaught exception.
"""

from __future__ import annotations


class IngestError(Exception):
    """A file or its metadata cannot be turned into a measurement.

    Attributes
    ----------
    status : int
        422 for content problems (the format is known but the content is wrong),
        415 for an unsupported format.
    title : str
        Short, stable summary ("Missing column"); the same for every instance of a problem.
    detail : str
        Names the problem concretely: the column, row, byte offset or value at fault and,
        where it helps, what would have been accepted.
    """

    def __init__(self, title: str, detail: str, *, status: int = 422) -> None:
        super().__init__(f"{title}: {detail}")
        self.status = int(status)
        self.title = title
        self.detail = detail

    def to_dict(self) -> dict[str, object]:
        """Problem-details fields (RFC 9457) without ``type``/``instance``."""
        return {"title": self.title, "status": self.status, "detail": self.detail}


def unsupported(detail: str) -> IngestError:
    """An :class:`IngestError` with status 415 (format not accepted at all)."""
    return IngestError("Unsupported format", detail, status=415)
