"""Closed-loop simulation of the DDFS under the paper's controllers (section 4, eq. 16, 20-35).

Pure numerics (numpy, scipy and numba): no web, database or plotting imports.

- :mod:`.plant`: the 5-DOF (or 2-DOF) model with damping, Stribeck friction, servo drives and
  sensors, discretised exactly over the 0.1 ms control period;
- :mod:`.trajectory`: the paper's sinusoid, trapezoid and S-curve moves, recorded references;
- :mod:`.controllers`: pid, master_slave, cross_coupled, nccsmc, ccsmc, designed on a design
  rig that may differ from the plant rig;
- :mod:`.law` / :mod:`.kernel`: the control law as matrices and the compiled loop;
- :mod:`.simulation`: one run with its errors and metrics; :mod:`.studies`: the paper's tables.
"""

from .controllers import CONTROLLERS, ControllerError, default_gains, design
from .kernel import closed_loop, compile_time_s, configure_cache
from .law import ControlLaw
from .plant import CONTROL_PERIOD_S, SENSORS, Plant, PlantError, SensorModel, build_plant
from .simulation import (METRICS, DivergenceError, SimulationResult, high_frequency_rms, run, simulate,
                         simulate_metrics, spectral_radius)
from .trajectory import Trajectory, TrajectoryError, from_arrays, point_to_point, sinusoid

__all__ = [
    "CONTROLLERS", "CONTROL_PERIOD_S", "ControlLaw", "ControllerError", "DivergenceError", "METRICS", "Plant",
    "PlantError", "SENSORS", "SensorModel", "SimulationResult", "Trajectory", "TrajectoryError", "build_plant",
    "closed_loop", "compile_time_s", "configure_cache", "default_gains", "design", "from_arrays",
    "high_frequency_rms", "point_to_point", "run", "simulate", "simulate_metrics", "sinusoid", "spectral_radius",
]
