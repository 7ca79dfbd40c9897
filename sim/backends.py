"""Backends: the implementations a triplet can be run through, all returning a `StereoResult`.

A backend is a function ``(config, left, center, right, **options) -> StereoResult`` registered
in :data:`BACKENDS` under the name the ``--backend`` flag takes. The numpy model is the
reference; the Amaranth simulator and Verilator backends register here as they land, with no
change to any other flag.
"""

from .model import run_model
from .result import StereoResult

__all__ = ["BACKENDS", "run_numpy"]


def run_numpy(config, left, center, right):
    """The numpy model (`trinocular.sim.model`), the executable specification."""
    model = run_model(config, left, center, right)
    return StereoResult(
        config=config,
        backend="numpy",
        maps=model.maps,
        nearest_disparity=model.peak.disparity,
        found=model.peak.found,
        peak_count=model.peak.peak_count,
        distance_cm=model.distance_cm,
        extra={"stages_in_gateware": [], "cycles": None},
    )


#: Backend name → runner.
BACKENDS = {
    "numpy": run_numpy,
}
