#!/usr/bin/env python3
"""Sweep the post filter's threshold and window over synthetic road scenes (the measurement
behind the defaults).

Renders scenes with the lead vehicle at 5 … 60 m and without one, in day light and at dusk, with
and without a vehicle in the next lane, over the *tuning* seeds (0 … N−1; the evaluation reports
on seeds from 100 on, `trinocular.sim.analysis.cases.REPORT_SEED`); runs each through the numpy
model once and applies the nearest-peak rule with every candidate threshold and window to the same
histograms. Prints, per threshold and window, how many vehicle scenes were detected within
±1 pixel of disparity of the truth and how many scenes gave a detection where there is no lead
vehicle.

    python scripts/sweep_defaults.py [--seeds N] [--thresholds 8,12,16,24] [--windows 1]
                                     [--preset half|paper] [--every-metre]

``--every-metre`` puts the lead vehicle at every metre from 5 to 60 m instead of the seven
distances of the original sweep (the parity blind spot lies between them); ``--preset`` picks the
rule swept: ``half`` (the default, half-pixel disparities, docs/model.md §2.1, whose windows
count half-pixel steps) or ``paper`` (whole pixels).
"""

import argparse
import multiprocessing
import os
import sys
from concurrent.futures import ProcessPoolExecutor

from trinocular.hdl.config import PRESETS, StereoConfig
from trinocular.sim.analysis.cases import TUNING_SEEDS
from trinocular.sim.model import nearest_peak, run_model, window_histogram
from trinocular.sim.scenes.road import SceneSpec, render_scene

DISTANCES = (5.0, 10.0, 15.0, 20.0, 30.0, 40.0, 60.0)
DENSE = tuple(float(d) for d in range(5, 61))
ILLUMINATIONS = (1.0, 0.25)
SECOND = (None, 25.0)


def histogram_of(job):
    """``(spec, true disparity or None, H)`` of one scene through the model."""
    base, spec = job
    scene = render_scene(base, spec)
    maps = run_model(base, scene.left, scene.center, scene.right).maps
    truth = None if spec.lead_distance_m is None else scene.truth["lead_disparity"]
    return spec, truth, maps["histogram"]


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seeds", type=int, default=len(TUNING_SEEDS),
                        help="tuning seeds 0 … N−1 (default %(default)s, "
                             "trinocular.sim.analysis.cases.TUNING_SEEDS)")
    parser.add_argument("--thresholds", default="8,12,16,24",
                        help="comma-separated histogram thresholds (default 8,12,16,24)")
    parser.add_argument("--windows", default="1",
                        help="comma-separated histogram windows, in disparity steps (default 1)")
    parser.add_argument("--preset", choices=list(PRESETS), default="half",
                        help="the rule swept: half (half-pixel disparities) or paper (whole "
                             "pixels) (default %(default)s)")
    parser.add_argument("--every-metre", action="store_true",
                        help="lead vehicle at every metre from 5 to 60 m")
    args = parser.parse_args()
    thresholds = [int(t) for t in args.thresholds.split(",")]
    windows = [int(w) for w in args.windows.split(",")]

    base = StereoConfig.preset(args.preset)
    configs = {(w, t): base.replace(histogram_window=w, histogram_threshold=t)
               for w in windows for t in thresholds}
    distances = DENSE if args.every_metre else DISTANCES
    specs = [SceneSpec(lead_distance_m=d, illumination=i, second_vehicle_m=s, seed=seed)
             for d in (*distances, None) for i in ILLUMINATIONS for s in SECOND
             for seed in range(args.seeds)]
    # tally[key][(distance, illumination)] = [detected within ±1 px, scenes]
    tally = {key: {} for key in configs}
    false_hits = dict.fromkeys(configs, 0)
    empty_scenes = 0
    context = multiprocessing.get_context("spawn")
    with ProcessPoolExecutor(os.cpu_count(), mp_context=context) as pool:
        runs = pool.map(histogram_of, [(base, spec) for spec in specs], chunksize=4)
        for n, (spec, truth, hist) in enumerate(runs, 1):
            print(f"\rscene {n}/{len(specs)}", end="", file=sys.stderr, flush=True)
            empty_scenes += truth is None
            for key, config in configs.items():
                peak = nearest_peak(hist, window_histogram(hist, config), config)
                if truth is None:
                    false_hits[key] += peak.found
                    continue
                ok = peak.found and abs(config.disparity_px(peak.disparity) - truth) <= 1
                cell = tally[key].setdefault((spec.lead_distance_m, spec.illumination), [0, 0])
                cell[0] += ok
                cell[1] += 1
    print(file=sys.stderr)

    rule = "half-pixel" if base.half_disparities else "paper's whole-pixel"
    print(f"{len(specs)} scenes, the {rule} rule ({args.seeds} tuning seeds, with/without a "
          "next-lane vehicle at 25 m); detected within ±1 px of disparity / scenes:")
    keys = list(configs)
    print("lead vehicle  light " + "".join(f"{f'w={w} T={t}':>11}" for w, t in keys))
    rows = sorted(next(iter(tally.values())))
    if not args.every_metre:
        for d, i in rows:
            cells = "".join(f"{f'{tally[k][(d, i)][0]}/{tally[k][(d, i)][1]}':>11}" for k in keys)
            print(f"{d:9g} m  {i:5g} {cells}")
    for i in ILLUMINATIONS:
        totals = [[sum(v[n] for (_, j), v in tally[k].items() if j == i) for n in (0, 1)]
                  for k in keys]
        cells = "".join(f"{f'{ok}/{n}':>11}" for ok, n in totals)
        print(f"  all 5-60 m  {i:5g} {cells}")
    cells = "".join(f"{f'{false_hits[k]}/{empty_scenes}':>11}" for k in keys)
    print(f"none: false detections {cells}")
    for key in keys:
        missed = sorted(((v[1] - v[0], d) for (d, _), v in tally[key].items() if v[0] < v[1]),
                        reverse=True)
        worst = {}
        for n, d in missed:
            worst[d] = worst.get(d, 0) + n
        listed = ", ".join(f"{d:g} m ({n})" for d, n in sorted(worst.items(),
                                                              key=lambda kv: -kv[1])[:8])
        print(f"w={key[0]} T={key[1]}: most missed: {listed or 'none'}")


if __name__ == "__main__":
    main()
