"""Rigs described from the paper, above both the dynamics core and identification.

A preset is fitted by :mod:`ddfs.science.identification.updating` with the model of
:mod:`ddfs.science.dynamics`, so it sits above both packages (import-linter's ``layers``
contract in pyproject.toml keeps it there):

``paper`` (:func:`paper_preset`)
    Table 1 and 2 read with the rotor inertia reflected onto the nut DOFs,
    J (2 pi / lead)^2; k_e, k_bx, k_bz, J_gz and J_gx fitted to Table 3's frequencies and its
    clear printed shape, and to the model end points of Figs. 10-12.
``paper_nut_mass`` (:func:`paper_preset_nut_mass`)
    The reading used before: Table 1's 7.5 kg nut masses alone on the nut DOFs, Table 1's
    inertias, four stiffnesses fitted to Table 3's frequencies.

See docs/paper-notes.md, section 5.
"""

from .comparison import TABLE3_SHAPE_USE, table3_comparison, zg_trend_comparison
from .paper_rig import (PRESET_FITS, PRESETS, paper_preset, paper_preset_fit, paper_preset_nut_mass,
                        paper_preset_nut_mass_fit, paper_preset_provenance, preset)

__all__ = [
    "PRESETS", "PRESET_FITS", "preset", "paper_preset", "paper_preset_fit", "paper_preset_nut_mass", "paper_preset_nut_mass_fit",
    "paper_preset_provenance", "table3_comparison", "zg_trend_comparison", "TABLE3_SHAPE_USE",
]
