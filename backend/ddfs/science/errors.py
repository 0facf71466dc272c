"""The one exception type the science core raises on purpose for input it cannot analyse.

Every refusal of the core (a rig value out of range, too few plateaus for a friction fit, a
trajectory the stage cannot follow) is an :class:`InvalidInput`, whose message names the bad
value. A job fails as "bad input" for these alone; any other exception, a ``ValueError`` from
a broadcasting mistake included, is an internal error (``ddfs.jobs.runner.is_bad_input``).
"""

from __future__ import annotations


class InvalidInput(ValueError):
    """Input the science core refuses, with a message that names the value and why."""
