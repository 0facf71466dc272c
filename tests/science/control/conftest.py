import pytest

from tests.science.control.rigs import closed_loop_rig


@pytest.fixture(scope="session")
def rig():
    """The rig every default gain is tuned on (:func:`tests.science.control.rigs.closed_loop_rig`)."""
    return closed_loop_rig()
