"""The bench's sensors: names, where they sit, what they measure and their resolution.

- Motor encoders ``enc_y1``/``enc_y2``: nut positions y1, y2 (DOFs 1-2 of eq. 12), resolution
  ``lead / 2^20`` (a 20-bit encoder on the screw), 5 nm when the rig has no lead.
- Grating scales ``scale_y1``/``scale_y2``: stage position along y at the two screw lines
  (x = -/+ L/2 in the plane of the screw axes, eq. 5 without the screw stretch), 0.1 um
  resolution as in the paper's synchronous-error test.
- Corner accelerometers ``acc_c<k>_<d>``: triaxial, at the four stage corners of
  :func:`ddfs.science.dynamics.default_corners`, directions x, y, z (eq. 8-9; the 5-DOF model
  moves corners in x through yaw only).
- Laser interferometer ``theta_gx``: stage pitch (rad).

Channel names stay within the 10 characters a UFF 58 response entity name holds.
"""

from __future__ import annotations

import numpy as np

from ..control.plant import ENCODER_BITS, GRATING_RESOLUTION_M
from ..dynamics import point_matrix
from ..errors import InvalidInput
from ..rig import RigParameters

__all__ = ["GRATING_RESOLUTION_M", "ENCODER_BITS", "encoder_resolution", "scale_vector", "accelerometer_channels",
           "CORNERS", "DIRECTIONS"]

# GRATING_RESOLUTION_M and ENCODER_BITS are the closed-loop plant's: the bench's sensors and
# the simulated feedback quantise alike.
_ENCODER_FALLBACK_M = 5e-9
CORNERS = ("c1", "c2", "c3", "c4")
DIRECTIONS = ("x", "y", "z")


def encoder_resolution(params: RigParameters) -> float:
    """Nut-position resolution of the motor encoder, m."""
    return params.lead / 2**ENCODER_BITS if params.lead else _ENCODER_FALLBACK_M


def scale_vector(params: RigParameters, axis: str) -> np.ndarray:
    """b (shape (5,)) with b . q = stage y at the grating scale of ``axis`` (``"y1"`` or ``"y2"``)."""
    if axis not in ("y1", "y2"):
        raise InvalidInput(f"axis must be 'y1' or 'y2', got {axis!r}")
    x = -params.L / 2.0 if axis == "y1" else params.L / 2.0
    return point_matrix(params, (x, 0.0, 0.0))[1]


def accelerometer_channels(directions=DIRECTIONS) -> dict[str, str]:
    """Channel name -> corner location (``"acc_c1_z"`` -> ``"c1.z"``)."""
    for d in directions:
        if d not in DIRECTIONS:
            raise InvalidInput(f"direction must be one of {DIRECTIONS}, got {d!r}")
    return {f"acc_{c}_{d}": f"{c}.{d}" for c in CORNERS for d in directions}
