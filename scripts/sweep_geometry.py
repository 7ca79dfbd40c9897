#!/usr/bin/env python3
"""Sweep the post filter's geometry check over cluttered road scenes (the measurement behind the
``robust`` preset; docs/model.md §3.1).

Renders scenes with ``--clutter`` none, light and heavy (``trinocular scene --clutter``), the lead
vehicle at every ``--step`` metres from 8 to 50 m (a car, a van or a truck by seed) and without
one, in day light and at dusk, over the *tuning* seeds (0 … N−1; the evaluation reports the
cluttered roads on seeds from ``trinocular.sim.evaluate.CLUTTER_SEED``, 200, on); runs each
through the numpy model once and applies the nearest-peak rule with every candidate
``min_object_height_m``, ``road_tolerance_m`` and ``histogram_threshold`` to the same histograms
and bin extents. Prints, per candidate and clutter, how many lead vehicles were
found within ±1 px of disparity and how many vehicle-free scenes reported one (phantoms).

    python scripts/sweep_geometry.py [--seeds N] [--step M] [--heights none,0.3,0.5,0.8]
                                     [--tolerances 0.3,0.5,1.0] [--thresholds 16,20,24]
                                     [--preset half|paper]
"""

import argparse
import itertools
import multiprocessing
import os
import sys
from concurrent.futures import ProcessPoolExecutor

from trinocular.hdl.config import PRESETS, StereoConfig
from trinocular.sim.evaluate import SWEEP_ILLUMINATIONS, TUNING_SEEDS, lead_kind_of
from trinocular.sim.model import (
    histogram,
    histogram_extents,
    nearest_peak,
    run_model,
    standing,
    window_histogram,
)
from trinocular.sim.scene import CLUTTER, SceneSpec, render_scene


def measure(job):
    """``(spec, true disparity or None, H, top, bottom)`` of one scene through the model (the
    histogram and the extents do not depend on the candidates)."""
    base, spec = job
    scene = render_scene(base, spec)
    disparity = run_model(base, scene.left, scene.center, scene.right).maps["disparity"]
    truth = None if spec.lead_distance_m is None else scene.truth["lead_disparity"]
    return (spec, truth, histogram(disparity, base), *histogram_extents(disparity, base))


def _numbers(text):
    return [None if t == "none" else float(t) for t in text.split(",")]


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seeds", type=int, default=len(TUNING_SEEDS),
                        help="tuning seeds 0 … N−1 (default %(default)s)")
    parser.add_argument("--step", type=float, default=3.0,
                        help="metres between lead-vehicle distances, 8 to 50 (default 3)")
    parser.add_argument("--heights", default="none,0.3,0.5,0.8",
                        help="min_object_height_m candidates, 'none' for no check")
    parser.add_argument("--tolerances", default="0.3,0.5,1.0",
                        help="road_tolerance_m candidates")
    parser.add_argument("--thresholds", default="16,20,24",
                        help="histogram_threshold candidates")
    parser.add_argument("--preset", choices=list(PRESETS), default="half",
                        help="the rule swept (default %(default)s)")
    args = parser.parse_args()
    base = StereoConfig.preset(args.preset)
    heights, tolerances = _numbers(args.heights), _numbers(args.tolerances)
    thresholds = [int(t) for t in args.thresholds.split(",")]
    candidates = {}
    for h, tol, t in itertools.product(heights, tolerances, thresholds):
        if h is None and tol != tolerances[0]:
            continue                 # the tolerance means nothing without the check
        candidates[h, tol, t] = base.replace(min_object_height_m=h, road_tolerance_m=tol,
                                             histogram_threshold=t)
    distances = [None]
    d = 8.0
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
        runs = pool.map(measure, [(base, spec) for spec in specs], chunksize=2)
        for n, (spec, truth, hist, top, bottom) in enumerate(runs, 1):
            print(f"\rscene {n}/{len(specs)}", end="", file=sys.stderr, flush=True)
            for key, config in candidates.items():
                peak = nearest_peak(hist, window_histogram(hist, config), config,
                                    standing(hist, top, bottom, config))
                cell = tally[key][spec.clutter]
                if truth is None:
                    cell[2] += peak.found
                    cell[3] += 1
                else:
                    cell[0] += peak.found and abs(config.disparity_px(peak.disparity) - truth) <= 1
                    cell[1] += 1
    print(file=sys.stderr)
    print(f"{len(specs)} scenes, the {args.preset} preset, {args.seeds} tuning seeds, light "
          f"{' and '.join(f'{i:g}' for i in SWEEP_ILLUMINATIONS)}; lead vehicles within ±1 px / "
          "scenes, phantoms / vehicle-free scenes, by clutter:")
    print(f"{'height':>7} {'tol':>5} {'T':>4} " +
          "".join(f"{c + ' lead':>14}{c + ' phantoms':>16}" for c in CLUTTER))
    for (h, tol, t), cells in tally.items():
        row = "".join(f"{f'{v[0]}/{v[1]}':>14}{f'{v[2]}/{v[3]}':>16}" for v in cells.values())
        print(f"{'none' if h is None else f'{h:g}':>7} {tol:5g} {t:4d} {row}")


if __name__ == "__main__":
    main()
