"""Backends: the implementations a triplet can be run through, all returning a `StereoResult`.

A backend is a function ``(config, left, center, right, **options) -> StereoResult`` registered
in :data:`BACKENDS` under the name the ``--backend`` flag takes. The numpy model is the
reference; the others run the gateware and must give the same maps.
"""

import sys

from ..hdl.tables import distance_table
from .model import CAMERAS, run_model, stereo
from .result import StereoResult

__all__ = ["BACKENDS", "GATEWARE_STAGES", "run_numpy", "run_amaranth"]

#: Every stage of the pipeline, in order, as ``stages_in_gateware`` names them.
GATEWARE_STAGES = ("gradient", "thinning", "segment_filter", "matcher", "post_filter")


def _result(config, backend, maps, peak, extra):
    return StereoResult(
        config=config,
        backend=backend,
        maps=maps,
        nearest_disparity=peak.disparity,
        found=peak.found,
        peak_count=peak.peak_count,
        distance_cm=int(distance_table(config)[peak.disparity]) if peak.found else 0,
        extra=extra,
    )


def run_numpy(config, left, center, right):
    """The numpy model (`trinocular.sim.model`), the executable specification."""
    model = run_model(config, left, center, right)
    return _result(config, "numpy", model.maps, model.peak,
                   {"stages_in_gateware": [], "cycles": None})


def run_amaranth(config, left, center, right, *, vcd=None, gaps=0.0, seed=0, progress=False):
    """The gateware in the Amaranth simulator.

    Today the three :class:`~trinocular.hdl.feature_extractor.FeatureExtractor` units run in
    gateware (gradient, thinning, segment filter) and the model matches their segment maps and
    filters the histogram; ``stages_in_gateware`` in the result says so, and ``cycles`` counts
    the simulated clock cycles. ``vcd`` writes a waveform (and a ``.gtkw`` beside it); ``gaps``
    is the probability of idle cycles before each pixel (seeded by ``seed``); ``progress`` shows
    a bar of simulated cycles on stderr when the run is long enough to need one.
    """
    from . import drive  # the simulator is loaded only when this backend runs

    images = {"left": left, "center": center, "right": right}
    expected = config.width * config.height + 4 * config.width
    bar = None
    if progress and expected > 4000:  # about three seconds of simulation
        from tqdm import tqdm
        bar = tqdm(total=expected, unit="cycle", unit_scale=True, file=sys.stderr,
                   desc="amaranth simulator", leave=False, mininterval=0.5)
    try:
        features, cycles = drive.run_feature_extractors(
            config, images, vcd=vcd, gaps=gaps, seed=seed,
            progress=None if bar is None else lambda: bar.update(1))
    finally:
        if bar is not None:
            bar.close()

    maps = {}
    segments = {}
    for camera in CAMERAS:
        f = features[camera][0]
        maps[f"gradient_{camera}"] = f["gradient"]
        for stage in ("edges", "segments"):
            for k, polarity in enumerate(("pos", "neg")):
                maps[f"{stage}_{camera}_{polarity}"] = f[stage][k]
        segments[camera] = f["segments"]
    tail, peak = stereo(config, segments)
    maps.update(tail)
    return _result(config, "amaranth", maps, peak, {
        "stages_in_gateware": list(GATEWARE_STAGES[:3]),
        "cycles": cycles,
    })


#: Backend name → runner.
BACKENDS = {
    "numpy": run_numpy,
    "amaranth": run_amaranth,
}
