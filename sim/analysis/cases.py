"""The evaluated cases: one scene through the model (and OpenCV's block matchers), the grids
and seeds the evaluation sweeps, and the pool that runs them on every core.

A :class:`Case` is one synthetic road scene with a lead vehicle (or none) measured by the core's
rules and by StereoBM/SGBM through the same post filter; a :class:`ClutterCase` one cluttered
road. Defaults are chosen on :data:`TUNING_SEEDS` and reported on :data:`REPORT_SEED` onwards
(clutter: :data:`CLUTTER_SEED` onwards), never the other way round.
"""

import multiprocessing
import os
import sys
from concurrent.futures import ProcessPoolExecutor
from dataclasses import dataclass

import cv2
import numpy as np

from ...hdl.config import PRESETS, StereoConfig
from .. import model
from ..scenes.road import LABELS, VEHICLE_KINDS, SceneSpec, render_scene

__all__ = ["DISTANCES", "ILLUMINATIONS", "TUNING_SEEDS", "REPORT_SEED", "CLUTTER_SEED", "Case",
           "ClutterCase", "scene_case", "clutter_case", "clutter_case_of", "distance_error",
           "accuracy", "match_binocular", "peer_disparity", "half_config", "geometry_config",
           "robust_config"]

DISTANCES = (5.0, 10.0, 15.0, 20.0, 30.0, 40.0, 60.0, 80.0)


ILLUMINATIONS = (1.0, 0.5, 0.25)


QUICK_DISTANCES = (10.0, 20.0, 40.0)


QUICK_ILLUMINATIONS = (1.0, 0.25)


#: The seeds the post-filter defaults were chosen on (``scripts/sweep_defaults.py``: 0…5); the
#: report's scenes start at :data:`REPORT_SEED`, so that no figure here comes from a tuning seed.
TUNING_SEEDS = range(6)


REPORT_SEED = 100


#: The detection sweep: every metre, day and dusk, many seeds, so that a failure between the
#: table's distances shows (the parity blind spot, at disparities near n + ½, is a few metres
#: wide at 30 to 60 m).
SWEEP_DISTANCES = tuple(float(d) for d in range(5, 81))


SWEEP_ILLUMINATIONS = (1.0, 0.5)


SWEEP_SEEDS = 8


QUICK_SWEEP_DISTANCES = (20.0, 34.0, 54.0)


#: The cluttered roads (``SceneSpec.clutter``): lead vehicles every 2 m from 8 to 50 m (cars,
#: vans and trucks by seed), day and dusk, and vehicle-free roads, on measuring seeds only
#: (from :data:`CLUTTER_SEED`; ``scripts/sweep_geometry.py`` tunes on 0…5).
CLUTTER_LEVELS = ("light", "heavy")


CLUTTER_DISTANCES = tuple(float(d) for d in range(8, 51, 2))


CLUTTER_SEEDS = 4


CLUTTER_FREE_SEEDS = 25


CLUTTER_SEED = 200


QUICK_CLUTTER_DISTANCES = (12.0, 40.0)


#: Sweeps of more scenes than this are spread over the machine's cores.
_POOL_FROM = 40


@dataclass
class Case:
    """One synthetic scene's outcome."""

    distance: float | None      # true lead distance, None without a lead vehicle
    illumination: float
    second: float | None
    seed: int
    true_disparity: float | None
    found: bool
    disparity: float            # pixels (x.5 with half_disparities)
    measured: float | None      # metres
    peer: dict                  # name -> measured metres or None

    @property
    def within_quantisation(self):
        """Found, and within ±1 disparity of the truth (the measurement's quantisation)."""
        return (self.found and self.true_disparity is not None and
                abs(self.disparity - self.true_disparity) <= 1)


def distance_error(measured_m, true_m, config):
    """``(error m, relative error, quantisation m)``: the quantisation is ``Z² / (f · B)``, the
    distance one disparity step spans at the true distance."""
    error = measured_m - true_m
    return error, error / true_m, true_m * true_m / config.distance_scale_m


def accuracy(disparity, truth, mask=None):
    """Fraction of pixels with a disparity (>= 0) and known truth (> 0) within 1 px of it.

    ``mask`` restricts the pixels further. Returns ``(fraction, pixels counted)``.
    """
    counted = (disparity >= 0) & (truth > 0)
    if mask is not None:
        counted &= mask
    n = int(counted.sum())
    if n == 0:
        return 0.0, 0
    return float(np.mean(np.abs(disparity[counted] - truth[counted]) <= 1)), n


def match_binocular(right, center, config):
    """Ablation, not the paper's method: centre–right matching only, ``R(x−d) & C'(x)``.

    :func:`trinocular.sim.model.match` with a left camera that confirms every pixel, so the
    left camera's confirmation (the "dual matching" of §4.3) drops out and the D / M rules stay.
    """
    everywhere = np.ones_like(np.asarray(center[0], dtype=bool))
    return model.match(right, center, (everywhere, everywhere), config)


def peak_of(disparity, config):
    """The post filter's result for a disparity map (:func:`trinocular.sim.model.post_filter`)."""
    return model.post_filter(disparity, config)[2]


def peer_disparity(kind, center, right, config):
    """OpenCV's disparity of the centre image against the right one, as integer pixels.

    ``kind`` is ``"StereoBM"`` (block 15, X-Sobel prefilter) or ``"StereoSGBM"`` (block 5).
    Invalid pixels are −1. A centre pixel at ``x`` is at ``x − d`` in the right image, which is
    OpenCV's left/right convention with the centre image as its "left".
    """
    n = ((config.max_disparity + 1 + 15) // 16) * 16
    if kind == "StereoBM":
        matcher = cv2.StereoBM_create(numDisparities=n, blockSize=15)
        matcher.setPreFilterType(cv2.STEREO_BM_PREFILTER_XSOBEL)
    else:
        matcher = cv2.StereoSGBM_create(minDisparity=0, numDisparities=n, blockSize=5,
                                        P1=8 * 25, P2=32 * 25, uniquenessRatio=10)
    raw = matcher.compute(center, right).astype(np.float64) / 16.0
    d = np.rint(raw).astype(np.int16)
    return np.where((raw >= 0) & (d <= config.max_disparity), d, -1).astype(np.int16)


def scene_case(config, spec, peers=True, table=None):
    """Render ``spec``, run the model (and the peers on the same centre edge pixels)."""
    scene = render_scene(config, spec)
    result = model.run_model(config, scene.left, scene.center, scene.right, table=table)
    peak = result.peak
    true_d = scene.truth["lead_disparity"]
    peer = {}
    if peers:
        edges = result.maps["segments_center_pos"] | result.maps["segments_center_neg"]
        for kind in ("StereoBM", "StereoSGBM"):
            d = peer_disparity(kind, scene.center, scene.right, config)
            p = peak_of(np.where(edges, d, -1), config)
            peer[kind] = config.distance_m(p.disparity) if p.found else None
    case = Case(spec.lead_distance_m, spec.illumination, spec.second_vehicle_m, spec.seed,
                true_d, peak.found, config.disparity_px(peak.disparity), result.distance_m, peer)
    return case, scene, result


@dataclass(frozen=True)
class ClutterCase:
    """One cluttered scene's outcome: ``found`` maps a rule (or peer) to ``(found, pixels)``."""

    clutter: str
    distance: float | None
    illumination: float
    seed: int
    true_disparity: float | None
    visible: float | None        # the share of the lead vehicle the centre camera sees
    found: dict
    in_lane: tuple = ()          # (far, near) disparities of other vehicles reaching into the
    #                              ego lane, rear to front: their sides span those depths

    def within(self, name):
        """Found by ``name`` within ±1 px of the lead vehicle, or of a vehicle nearer than it
        that reaches into the ego lane (one changing lanes in front of it: the nearest object
        in the lane is the right answer)."""
        hit, px = self.found[name]
        if not hit or self.true_disparity is None:
            return False
        spans = [(self.true_disparity, self.true_disparity),
                 *(s for s in self.in_lane if s[1] > self.true_disparity)]
        return any(far - 1 <= px <= near + 1 for far, near in spans)

    def phantom(self, name):
        """On a road without a lead vehicle, ``name`` reported an object that is none of the
        vehicles reaching into the ego lane (a vehicle changing lanes is a real one, at any
        depth along its side)."""
        hit, px = self.found[name]
        return hit and not any(far - 1 <= px <= near + 1 for far, near in self.in_lane)


#: The fields of the geometry check of the peak (docs/model.md §3.1), as the geometry and robust
#: presets set them for the peers' post filter.
GEOMETRY_FIELDS = ("min_object_height_m", "road_tolerance_m", "near_tolerance_m",
                   "standing_pixels")

#: The presets the cluttered roads compare.
CLUTTER_PRESETS = ("paper", "half", "geometry", "robust")


def clutter_rules():
    """The rules the cluttered roads compare, by name: the presets, and the post filter the
    peers' disparities (whole pixels) go through, the paper's with the geometry check."""
    rules = {name: StereoConfig.preset(name) for name in CLUTTER_PRESETS}
    geometry = PRESETS["geometry"]
    peers = rules["paper"].replace(**{name: geometry[name] for name in GEOMETRY_FIELDS})
    return rules, peers


def clutter_case(spec):
    """Render a cluttered ``spec`` once and measure it with every rule and peer. The geometry
    preset's matching is the half preset's, so its peak comes from the same disparity map; the
    robust preset's support rule matches anew."""
    rules, peer_rule = clutter_rules()
    scene = render_scene(rules["half"], spec)
    images = (scene.left, scene.center, scene.right)
    paper = model.run_model(rules["paper"], *images).peak
    half = model.run_model(rules["half"], *images)
    geometry = peak_of(half.maps["disparity"], rules["geometry"])
    robust = model.run_model(rules["robust"], *images).peak
    found = {name: (peak.found, rules[name].disparity_px(peak.disparity))
             for name, peak in (("paper", paper), ("half", half.peak), ("geometry", geometry),
                                ("robust", robust))}
    edges = half.maps["segments_center_pos"] | half.maps["segments_center_neg"]
    for kind in ("StereoBM", "StereoSGBM"):
        d = peer_disparity(kind, scene.center, scene.right, peer_rule)
        p = peak_of(np.where(edges, d, -1), peer_rule)
        found[kind] = (p.found, float(p.disparity))
    return clutter_case_of(spec, scene.truth, found, rules["half"].lane_half_width_m)


def clutter_case_of(spec, truth, found, gate):
    """The :class:`ClutterCase` of a scene of ``spec`` with ``truth`` (its ``truth.json``) and
    the rules' ``found``: the vehicles of the clutter reaching into the lateral ``gate``
    (metres) are the ones a right answer may also name."""
    in_lane = tuple((o["far_disparity"], o["disparity"]) for o in truth["objects"]
                    if o["label"] == LABELS["other_vehicle"] and abs(o["x"]) - o["width"] / 2
                    <= gate)
    return ClutterCase(spec.clutter, spec.lead_distance_m, spec.illumination, spec.seed,
                       truth["lead_disparity"], truth["lead_visible"], found, in_lane)


def lead_kind_of(seed):
    """The lead vehicle's kind in a cluttered scene of ``seed``: car, van and truck in turn, so
    that every kind is measured (and tuned: ``scripts/sweep_geometry.py``) alike."""
    kinds = list(VEHICLE_KINDS)
    return kinds[seed % len(kinds)]


def cluttered_roads(quick):
    distances = QUICK_CLUTTER_DISTANCES if quick else CLUTTER_DISTANCES
    seeds, free = (1, 2) if quick else (CLUTTER_SEEDS, CLUTTER_FREE_SEEDS)
    specs = [SceneSpec(lead_distance_m=d, illumination=i, clutter=c, seed=CLUTTER_SEED + s,
                       lead_kind=lead_kind_of(s))
             for c in CLUTTER_LEVELS for d in distances for i in SWEEP_ILLUMINATIONS
             for s in range(seeds)]
    specs += [SceneSpec(lead_distance_m=None, illumination=i, clutter=c, seed=CLUTTER_SEED + s)
              for c in CLUTTER_LEVELS for i in SWEEP_ILLUMINATIONS for s in range(free)]
    return _parallel(clutter_case, specs, "cluttered roads", chunksize=2)


def show_progress(label, n, total):
    print(f"\revaluate: {label} {n}/{total}", end="" if n < total else "\n", file=sys.stderr,
          flush=True)


def _case_of(job):
    config, spec, peers, table = job
    return scene_case(config, spec, peers=peers, table=table)[0]


def _cases(config, specs, *, peers=True, table=None, label="scenes"):
    """The :class:`Case` of every spec, in order, on all cores when there are many."""
    return _parallel(_case_of, [(config, spec, peers, table) for spec in specs], label)


def _parallel(function, jobs, label, chunksize=4):
    """``function`` of every job, in order, with progress; on all cores when there are many."""
    if len(jobs) < _POOL_FROM or (os.cpu_count() or 1) == 1:
        return _collect(map(function, jobs), label, len(jobs))
    context = multiprocessing.get_context("spawn")
    with ProcessPoolExecutor(os.cpu_count(), mp_context=context) as pool:
        return _collect(pool.map(function, jobs, chunksize=chunksize), label, len(jobs))


def _collect(results, label, total):
    cases = []
    for case in results:
        cases.append(case)
        show_progress(label, len(cases), total)
    return cases


def table_sweep(config, distances, illuminations, seeds, table=None, peers=True, label="scenes"):
    specs = [SceneSpec(lead_distance_m=d, illumination=i, second_vehicle_m=s,
                       seed=REPORT_SEED + seed)
             for d in (*distances, None) for i in illuminations for s in (None, 25.0)
             for seed in range(seeds)]
    return _cases(config, specs, peers=peers, table=table, label=label)


def detection_sweep(config, distances, illuminations, seeds, peers=True):
    """A lead vehicle at each of ``distances``, each light, ``seeds`` report seeds; no vehicle in
    the next lane (the table's sweep has those)."""
    specs = [SceneSpec(lead_distance_m=d, illumination=i, seed=REPORT_SEED + seed)
             for d in distances for i in illuminations for seed in range(seeds)]
    return _cases(config, specs, peers=peers,
                  label=f"every metre, {config.preset_name or 'custom'} preset")


def empty_sweep(config, illuminations, seeds):
    """No lead vehicle, each light, ``seeds`` report seeds, with and without a vehicle in the
    next lane at 25 m: every detection is a false one."""
    specs = [SceneSpec(lead_distance_m=None, illumination=i, second_vehicle_m=second,
                       seed=REPORT_SEED + seed)
             for i in illuminations for second in (None, 25.0) for seed in range(seeds)]
    return _cases(config, specs, peers=False, label="no vehicle")


def half_config(config):
    """The half-pixel rule beside ``config``: the same, with the ``half`` preset's fields
    (:data:`~trinocular.hdl.config.PRESETS`)."""
    return config.replace(**PRESETS["half"])


def geometry_config(config):
    """The geometry preset (the defaults) beside ``config``: the same, with its fields."""
    return config.replace(**PRESETS["geometry"])


def robust_config(config):
    """The robust preset beside ``config``: the same, with the ``robust`` preset's fields."""
    return config.replace(**PRESETS["robust"])


def peer_within(case, kind, config):
    """Whether peer ``kind`` found the lead vehicle within ±1 disparity (in metres at its
    distance, ``Z² / (f · B)``)."""
    quantum = case.distance * case.distance / config.distance_scale_m
    return case.peer[kind] is not None and abs(case.peer[kind] - case.distance) <= quantum
