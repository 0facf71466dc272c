"""What the page asks of a dataset's views: one figure or all, the picked channels, the range."""

from __future__ import annotations

from dataclasses import dataclass

#: Points per channel of a time plot: one min/max pair per two pixels of a 1,400 px plot, which
#: looks the same as one per pixel and halves the response.
DEFAULT_POINTS = 1400
MIN_POINTS, MAX_POINTS = 4, 20_000


@dataclass(frozen=True)
class ViewRequest:
    """``view``: one figure id (a refetch), None for all; ``channels``: the picked channels (or
    FRF pairs) of that figure, None for its defaults; ``x_min``/``x_max``: the visible range of
    its x axis (SI), None for the whole record; ``max_points``: per channel."""

    view: str | None = None
    channels: tuple[str, ...] | None = None
    x_min: float | None = None
    x_max: float | None = None
    max_points: int = DEFAULT_POINTS

    def wants(self, figure_id: str) -> bool:
        return self.view is None or self.view == figure_id

    def picked(self, figure_id: str) -> tuple[str, ...] | None:
        """The channels picked for ``figure_id`` (only a refetch of that figure picks)."""
        return self.channels if self.view == figure_id else None

    def url(self, dataset_id: int, figure_id: str) -> str:
        return f"/api/v1/datasets/{dataset_id}/figures?view={figure_id}&max_points={self.max_points}"
