#!/usr/bin/env python3
"""Benchmark: the numpy model's time per 256×256 triplet (Dmax 96) beside OpenCV StereoBM.

Both run in this process on the same synthetic road-scene triplet, interleaved, so machine load
affects them alike; medians over the repeats, and their ratio, are printed. StereoBM gets block
15 and 96 disparities on the centre–right pair (the software a user could pick instead; it does
one pair, the model does three feature extractions, two matchings and the post filter).

    python scripts/bench_model.py [--repeats N]
"""

import argparse
import statistics
import time

import cv2

from trinocular.hdl.config import StereoConfig
from trinocular.sim.model import run_model
from trinocular.sim.scenes.road import SceneSpec, render_scene


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=21, help="timed runs of each (default 21)")
    args = parser.parse_args()

    config = StereoConfig()
    scene = render_scene(config, SceneSpec(lead_distance_m=15.0, seed=1))
    bm = cv2.StereoBM_create(numDisparities=96, blockSize=15)
    # StereoBM wants the left image of a pair: the centre one, with the right one beside it.
    runs = {
        "numpy model (3 cameras, full pipeline)":
            lambda: run_model(config, scene.left, scene.center, scene.right),
        "OpenCV StereoBM (block 15, 96 disp., 1 pair)":
            lambda: bm.compute(scene.center, scene.right),
    }
    for fn in runs.values():  # warm-up: caches, lazy initialisation
        fn()
    times = {name: [] for name in runs}
    for _ in range(args.repeats):
        for name, fn in runs.items():
            start = time.perf_counter()
            fn()
            times[name].append(time.perf_counter() - start)

    print(f"256x256 triplet, Dmax 96, {args.repeats} interleaved repeats, medians:")
    base = statistics.median(times["OpenCV StereoBM (block 15, 96 disp., 1 pair)"])
    for name, ts in times.items():
        med = statistics.median(ts)
        print(f"  {name:46s} {1000 * med:8.2f} ms/frame  ({med / base:5.2f}x StereoBM, "
              f"min {1000 * min(ts):.2f} ms)")
    model_med = statistics.median(times["numpy model (3 cameras, full pipeline)"])
    verdict = "meets" if model_med <= 0.050 else "MISSES"
    print(f"target: model <= 50 ms median: {verdict} ({1000 * model_med:.1f} ms)")


if __name__ == "__main__":
    main()
