"""Virtual test bench: the files a real DDFS bench produces, generated from a known rig.

Every generator takes a :class:`~ddfs.science.rig.RigParameters` and a
``numpy.random.Generator`` and returns a :class:`BenchRecord` (measurement, dataset kind,
metadata and the truth that generated it). Linear responses are simulated exactly through the
5-DOF model (modal superposition, exact first-order-hold discretisation, :mod:`.linear`);
friction follows eq. 20, masses eq. 21; the synchronous-error and pitch runs are closed-loop
simulations of :mod:`ddfs.science.control` with the truth rig as the plant (:mod:`.servo`, :mod:`.motion`).
"""

from .campaign import CampaignPlan, campaign, configurations
from .friction_runs import equivalent_masses, friction_plateau_run, friction_points, friction_truth
from .hammer import hammer_test
from .linear import ModalSimulator
from .motion import accel_run, pitch_error_run, quasi_static_pitch_per_acceleration, trapezoid_profile
from .record import BenchRecord, add_noise, modal_truth, quantise
from .servo import CONTROLLER_NAME, sync_error_run
from .sweep import sweep_sine_run

__all__ = [
    "BenchRecord", "CampaignPlan", "CONTROLLER_NAME", "ModalSimulator", "accel_run", "add_noise", "campaign",
    "configurations", "equivalent_masses", "friction_plateau_run", "friction_points", "friction_truth", "hammer_test",
    "modal_truth", "pitch_error_run", "quantise", "quasi_static_pitch_per_acceleration", "sweep_sine_run",
    "sync_error_run", "trapezoid_profile",
]
