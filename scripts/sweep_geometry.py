#!/usr/bin/env python3
"""Sweep the post filter's geometry check over cluttered road scenes (the measurement behind the
``geometry`` and ``robust`` presets; docs/model.md §3.1).

Renders scenes with ``--clutter`` none, light and heavy (``trinocular scene --clutter``), the lead
vehicle at every ``--step`` metres from 5 to 50 m (a car, a van or a truck by seed) and without
one, in day light and at dusk, over the *tuning* seeds (0 … N−1; the evaluation reports the
cluttered roads on seeds from ``trinocular.sim.analysis.cases.CLUTTER_SEED``, 200, on); runs each
through the numpy model once and applies the post filter with every candidate
``min_object_height_m``, ``road_tolerance_m``, ``near_tolerance_m``, ``standing_pixels`` and
``histogram_threshold`` to the same disparity map. Prints, per candidate and clutter, how many
lead vehicles were found within ±1 px of disparity and how many vehicle-free scenes reported one
(phantoms), scored as
``trinocular evaluate`` scores them (a vehicle of the clutter reaching into the lane is a real
object, not a phantom).

    python scripts/sweep_geometry.py [--seeds N] [--step M] [--heights none,0.5]
                                     [--tolerances 0.2,0.3,0.4,0.5] [--near 0.3,0.6,0.9,1.2]
                                     [--pixels 1,3,5] [--thresholds 20] [--preset half|paper]
                                     [--pixel-rule largest|support]
"""

import argparse
import itertools
import multiprocessing
import os
import sys
from concurrent.futures import ProcessPoolExecutor

from trinocular.hdl.config import PIXEL_RULES, PRESETS, StereoConfig
from trinocular.sim.analysis.cases import (
    SWEEP_ILLUMINATIONS,
    TUNING_SEEDS,
    clutter_case_of,
    lead_kind_of,
)
from trinocular.sim.model import post_filter, run_model
from trinocular.sim.scenes.road import CLUTTER, SceneSpec, render_scene


def measure(job):
    """The :class:`~trinocular.sim.analysis.cases.ClutterCase` of one scene, ``found`` by candidate
    key: the scene is rendered and matched once, the post filter run with each candidate."""
    base, spec, candidates = job
    scene = render_scene(base, spec)
    disparity = run_model(base, scene.left, scene.center, scene.right).maps["disparity"]
    found = {}
    for key, config in candidates.items():
        peak = post_filter(disparity, config)[2]
        found[key] = (peak.found, config.disparity_px(peak.disparity))
    return clutter_case_of(spec, scene.truth, found, base.lane_half_width_m)


def _numbers(text):
    return [None if t == "none" else float(t) for t in text.split(",")]


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seeds", type=int, default=len(TUNING_SEEDS),
                        help="tuning seeds 0 … N−1 (default %(default)s)")
    parser.add_argument("--step", type=float, default=3.0,
                        help="metres between lead-vehicle distances, 5 to 50 (default 3)")
    parser.add_argument("--heights", default="none,0.5",
                        help="min_object_height_m candidates, 'none' for no check")
    parser.add_argument("--tolerances", default="0.2,0.3,0.4,0.5",
                        help="road_tolerance_m candidates")
    parser.add_argument("--near", default="0.3,0.6,0.9,1.2",
                        help="near_tolerance_m candidates")
    parser.add_argument("--pixels", default="1,3,5", help="standing_pixels candidates")
    parser.add_argument("--thresholds", default="20",
                        help="histogram_threshold candidates")
    parser.add_argument("--preset", choices=list(PRESETS), default="half",
                        help="the rule swept (default %(default)s)")
    parser.add_argument("--pixel-rule", choices=PIXEL_RULES, default="largest",
                        help="the per-pixel rule of the matching (support: docs/model.md §2.2, "
                             "with the streaming matcher; default %(default)s)")
    args = parser.parse_args()
    base = StereoConfig.preset(args.preset)
    if args.pixel_rule == "support":
        base = base.replace(matcher="streaming", pixel_rule="support")
    heights, tolerances = _numbers(args.heights), _numbers(args.tolerances)
    nears = _numbers(args.near)
    pixels = [int(p) for p in args.pixels.split(",")]
    thresholds = [int(t) for t in args.thresholds.split(",")]
    candidates = {}
    for h, tol, near, k, t in itertools.product(heights, tolerances, nears, pixels, thresholds):
        if h is None and (tol, near, k) != (tolerances[0], nears[0], pixels[0]):
            continue                 # the tolerances and pixels mean nothing without the check
        candidates[h, tol, near, k, t] = base.replace(
            min_object_height_m=h, road_tolerance_m=tol, near_tolerance_m=near,
            standing_pixels=k, histogram_threshold=t)
    distances = [None]
    d = 5.0
    while d <= 50.0:
        distances.append(d)
        d += args.step
    specs = [SceneSpec(lead_distance_m=d, illumination=i, seed=seed, clutter=clutter,
                       lead_kind=lead_kind_of(seed))
             for clutter in CLUTTER for d in distances for i in SWEEP_ILLUMINATIONS
             for seed in range(args.seeds)]
    # tally[key][clutter] = [vehicles within ±1 px, vehicles, phantoms, vehicle-free scenes]
    tally = {key: {c: [0, 0, 0, 0] for c in CLUTTER} for key in candidates}
    context = multiprocessing.get_context("spawn")
    with ProcessPoolExecutor(os.cpu_count(), mp_context=context) as pool:
        cases = pool.map(measure, [(base, spec, candidates) for spec in specs], chunksize=2)
        for n, case in enumerate(cases, 1):
            print(f"\rscene {n}/{len(specs)}", end="", file=sys.stderr, flush=True)
            for key in candidates:
                cell = tally[key][case.clutter]
                if case.distance is None:
                    cell[2] += case.phantom(key)
                    cell[3] += 1
                else:
                    cell[0] += case.within(key)
                    cell[1] += 1
    print(file=sys.stderr)
    print(f"{len(specs)} scenes, the {args.preset} preset, pixel rule {args.pixel_rule}, "
          f"{args.seeds} tuning seeds, light "
          f"{' and '.join(f'{i:g}' for i in SWEEP_ILLUMINATIONS)}; lead vehicles within ±1 px / "
          "scenes, phantoms / vehicle-free scenes, by clutter:")
    print(f"{'height':>7} {'tol':>5} {'near':>5} {'px':>3} {'T':>4} " +
          "".join(f"{c + ' lead':>14}{c + ' phantoms':>16}" for c in CLUTTER))
    for (h, tol, near, k, t), cells in tally.items():
        row = "".join(f"{f'{v[0]}/{v[1]}':>14}{f'{v[2]}/{v[3]}':>16}" for v in cells.values())
        print(f"{'none' if h is None else f'{h:g}':>7} {tol:5g} {near:5g} {k:3d} {t:4d} {row}")


if __name__ == "__main__":
    main()
