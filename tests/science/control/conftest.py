import pytest

from ddfs.science.dynamics import paper_preset


@pytest.fixture(scope="session")
def rig():
    """The paper rig in the reflected-rotor reading (issue 15): Table 1 and 2 with the rotor inertia
    J (2 pi / lead)^2 on the nut DOFs and the stiffnesses and inertias that reading fits to Table 3
    (the review's values). The default gains are tuned on it; it becomes the preset itself once
    issue 15's preset is on main."""
    table = paper_preset()
    return table.with_changes(m_y1=7.53 + 263.7, m_y2=7.61 + 260.6, k_e1=1.1e8, k_e2=1.1e8, k_bx=5.7e7, k_bz=2.9e8,
                              J_gz=13.0, J_gx=13.0)
