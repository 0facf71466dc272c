"""Fixtures of the job tests."""

from __future__ import annotations

from typing import Iterator

import pytest

from tests.jobs import fault_kinds


@pytest.fixture
def test_kinds() -> Iterator[None]:
    """The fault kinds (``test_slow``, ``test_nan``, ``test_bad_result``) registered in this
    process for one test; the registry is as before afterwards."""
    with fault_kinds.registered():
        yield
