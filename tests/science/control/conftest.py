import pytest

from ddfs.science.presets import paper_preset


@pytest.fixture(scope="session")
def rig():
    """The paper rig in the reflected-rotor reading (issue 15): Table 1 and 2 with the rotor inertia
    J (2 pi / lead)^2 on the nut DOFs and the stiffnesses and inertias that reading fits to Table 3
    and Figs. 10-12. The default gains are tuned on it."""
    return paper_preset()
