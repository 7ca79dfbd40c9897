#!/usr/bin/env python3
"""Sweep the post filter's threshold over synthetic road scenes (the measurement behind defaults).

Renders scenes with the lead vehicle at 5 … 60 m and without one, in day light and at dusk, with
and without a vehicle in the next lane, over several seeds; runs each through the numpy model
once (default configuration) and applies the nearest-peak rule with every candidate threshold to
the same histograms. Prints, per threshold, how many vehicle scenes were detected within ±1
disparity of the truth and how many scenes gave a detection where there is no lead vehicle.

    python scripts/sweep_defaults.py [--seeds N] [--thresholds 8,12,16,24]
"""

import argparse
import sys

from trinocular.hdl.config import StereoConfig
from trinocular.sim.model import nearest_peak, run_model
from trinocular.sim.scene import SceneSpec, render_scene

DISTANCES = (5.0, 10.0, 15.0, 20.0, 30.0, 40.0, 60.0, None)
ILLUMINATIONS = (1.0, 0.25)
SECOND = (None, 25.0)


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seeds", type=int, default=6, help="seeds per case (default 6)")
    parser.add_argument("--thresholds", default="8,12,16,24",
                        help="comma-separated histogram thresholds to compare (default 8,12,16,24)")
    args = parser.parse_args()
    thresholds = [int(t) for t in args.thresholds.split(",")]

    base = StereoConfig()
    configs = {t: base.replace(histogram_threshold=t) for t in thresholds}
    # tally[t][(distance, illumination)] = [detected within ±1, scenes]
    tally = {t: {} for t in thresholds}
    false_hits = {t: 0 for t in thresholds}
    empty_scenes = 0
    cases = [(d, i, s, seed) for d in DISTANCES for i in ILLUMINATIONS for s in SECOND
             for seed in range(args.seeds)]
    for n, (distance, illumination, second, seed) in enumerate(cases, 1):
        print(f"\rscene {n}/{len(cases)}", end="", file=sys.stderr, flush=True)
        spec = SceneSpec(lead_distance_m=distance, illumination=illumination,
                         second_vehicle_m=second, seed=seed)
        scene = render_scene(base, spec)
        maps = run_model(base, scene.left, scene.center, scene.right).maps
        if distance is None:
            empty_scenes += 1
        for t, config in configs.items():
            peak = nearest_peak(maps["histogram"], maps["windowed_histogram"], config)
            if distance is None:
                false_hits[t] += peak.found
                continue
            ok = peak.found and abs(peak.disparity - scene.truth["lead_disparity"]) <= 1
            cell = tally[t].setdefault((distance, illumination), [0, 0])
            cell[0] += ok
            cell[1] += 1
    print(file=sys.stderr)

    print(f"{len(cases)} scenes ({args.seeds} seeds, with/without a next-lane vehicle at 25 m); "
          "detected within ±1 d / scenes:")
    keys = sorted(next(iter(tally.values())))
    print("lead vehicle  light " + "".join(f"{f'T={t}':>8}" for t in thresholds))
    for d, i in keys:
        cells = "".join(f"{f'{tally[t][(d, i)][0]}/{tally[t][(d, i)][1]}':>8}" for t in thresholds)
        print(f"{d:9g} m  {i:5g} {cells}")
    cells = "".join(f"{f'{false_hits[t]}/{empty_scenes}':>8}" for t in thresholds)
    print(f"none: false detections {cells}")

if __name__ == "__main__":
    main()
