"""Job kinds, one module each; importing this package registers them all."""

from ddfs.jobs.kinds import (  # noqa: F401  (registration on import)
    frf_estimate,
    friction_fit,
    mass_identify,
    modal_analysis,
    modal_compare,
    modal_extract,
    model_update,
)
