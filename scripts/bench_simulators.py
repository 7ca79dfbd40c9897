#!/usr/bin/env python3
"""Benchmark: simulated cycles per second of the Amaranth simulator and of Verilator, and wall
time per 256×256 frame (Dmax 96) of the numpy model, Verilator and OpenCV StereoBM.

Everything runs in this process on the same inputs; repeated figures are medians of
interleaved runs. The Verilator build is timed separately, into a fresh cache folder.

    python scripts/bench_simulators.py [--repeats N] [--no-build]
"""

import argparse
import os
import statistics
import tempfile
import time

import cv2

from trinocular.hdl.config import StereoConfig
from trinocular.sim.gateware import core_runner, verilated
from trinocular.sim.model import run_model
from trinocular.sim.scenes.road import SceneSpec, render_scene


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=7, help="timed runs of each (default 7)")
    parser.add_argument("--no-build", action="store_true",
                        help="do not time a fresh Verilator build (use the cache)")
    args = parser.parse_args()

    # 1. The same small configuration in both simulators.
    small = StereoConfig(width=64, height=32, max_disparity=12)
    scene = render_scene(small, SceneSpec(lead_distance_m=None, seed=3))
    images = (scene.left, scene.center, scene.right)
    verilated.build(small)
    amaranth_rates, verilator_rates = [], []
    for _ in range(max(1, args.repeats // 2)):
        start = time.perf_counter()
        (frame,) = core_runner.run_core(small, [images])
        amaranth_rates.append((frame["cycles"] + 1) / (time.perf_counter() - start))
        v = verilated.run(small, *images, quiet=True)
        verilator_rates.append(v["total_cycles"] / v["loop_seconds"])
    a, v = statistics.median(amaranth_rates), statistics.median(verilator_rates)
    print(f"simulated cycles per second, {small.width}x{small.height} Dmax "
          f"{small.max_disparity} core ({frame['cycles']} cycles a frame):")
    print(f"  Amaranth simulator (pysim)       {a:12,.0f} cycles/s")
    print(f"  Verilator (harness cycle loop)   {v:12,.0f} cycles/s   {v / a:8,.0f}x Amaranth "
          f"(target >= 1000x: {'meets' if v / a >= 1000 else 'MISSES'})")

    # 2. A full frame.
    full = StereoConfig()
    scene = render_scene(full, SceneSpec(lead_distance_m=20.0, seed=1))
    images = (scene.left, scene.center, scene.right)
    if not args.no_build:
        with tempfile.TemporaryDirectory() as cache:
            old = os.environ.get("TRINOCULAR_CACHE")
            os.environ["TRINOCULAR_CACHE"] = cache
            start = time.perf_counter()
            verilated.build(full, quiet=True)
            build = time.perf_counter() - start
            if old is None:
                del os.environ["TRINOCULAR_CACHE"]
            else:
                os.environ["TRINOCULAR_CACHE"] = old
        print(f"Verilator build of the 256x256 core (export + compile, fresh cache): "
              f"{build:.1f} s")
    verilated.build(full, quiet=True)
    bm = cv2.StereoBM_create(numDisparities=96, blockSize=15)
    runs = {
        "numpy model (3 cameras, whole pipeline)": lambda: run_model(full, *images),
        "Verilator (exported Verilog, whole core)": lambda: verilated.run(full, *images,
                                                                          quiet=True),
        "OpenCV StereoBM (block 15, 96 disp., 1 pair)": lambda: bm.compute(scene.center,
                                                                           scene.right),
    }
    times = {name: [] for name in runs}
    for fn in runs.values():
        fn()
    for _ in range(args.repeats):
        for name, fn in runs.items():
            start = time.perf_counter()
            fn()
            times[name].append(time.perf_counter() - start)
    base = statistics.median(times["OpenCV StereoBM (block 15, 96 disp., 1 pair)"])
    print(f"wall time per 256x256 frame, Dmax 96, medians of {args.repeats}:")
    for name, ts in times.items():
        med = statistics.median(ts)
        print(f"  {name:46s} {1000 * med:9.2f} ms  ({med / base:7.1f}x StereoBM)")
    v_med = statistics.median(times["Verilator (exported Verilog, whole core)"])
    print(f"target: a full frame under Verilator in under 2 s: "
          f"{'meets' if v_med < 2 else 'MISSES'} ({v_med:.2f} s, harness start and file "
          "input/output included)")


if __name__ == "__main__":
    main()
