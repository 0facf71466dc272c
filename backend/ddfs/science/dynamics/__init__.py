"""The dynamics core: the paper's 5-DOF DCG model and the normal 2-DOF model, modal analysis,
MAC, corner kinematics, model FRFs, vectorised sweeps with MAC tracking. The paper rig
presets sit above this package, in :mod:`ddfs.science.presets`."""

from .frf import DEFAULT_DAMPING_RATIO, QUANTITIES, frf
from .kinematics import corner_displacements, default_corners, location_vector, point_matrix
from .mac import mac
from .modal import (MODE_NAMES, MODE_ROLES, EigenSolution, ModalResult, Mode, classify_modes, mode_roles, modes,
                    role_of_name, solve_eigen)
from .model import (DOFS, MODELS, SpringLayout, mass_matrix, model_inputs, spring_layout, stiffness_matrix,
                    stiffness_matrix_eq15, system_matrices)
from .sweep import SweepResult, sweep, track_modes

__all__ = [
    "DEFAULT_DAMPING_RATIO", "QUANTITIES", "frf",
    "corner_displacements", "default_corners", "location_vector", "point_matrix",
    "mac",
    "MODE_NAMES", "MODE_ROLES", "EigenSolution", "ModalResult", "Mode", "classify_modes", "mode_roles", "modes",
    "role_of_name", "solve_eigen",
    "DOFS", "MODELS", "SpringLayout", "mass_matrix", "model_inputs", "spring_layout", "stiffness_matrix",
    "stiffness_matrix_eq15", "system_matrices",
    "SweepResult", "sweep", "track_modes",
]
