"""The rig the closed-loop tests run on (the science tests' fixture and the job tests' rig)."""

from ddfs.science.presets import paper_preset


def closed_loop_rig():
    """The paper preset: Table 1 and 2 read with the rotor inertia reflected onto the nut DOFs
    (issue 15), the rig every default gain is tuned on."""
    return paper_preset()
