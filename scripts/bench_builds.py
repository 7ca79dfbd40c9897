#!/usr/bin/env python3
"""Benchmark: a Verilator build with the PROMs' words in files (``$readmemh``) beside one with
the words written out statement by statement, and one that finds Verilator's runtime compiled
in the cache; same config, same run.

The Verilog of a core (``verilated.Probe``) is exported once, timed, and its memories counted;
then each form is built (export included) into a new cache folder: ``words`` and ``files``
into an empty one (``verilated.MEMORY_FILES`` off and on), ``files, runtime cached`` into one
where the same build was made first, untimed, and removed with the runtime's objects kept
(the forms interleaved, so machine load affects them alike). Each build runs one road-scene triplet:
every map and the post filter's output must equal the numpy model's. Medians of the repeats
and their ratios to the first form are printed.

    python scripts/bench_builds.py [--width W --height H --max-disparity D] [--repeats N]

About four minutes at the defaults with one repeat; progress on stderr.
"""

import argparse
import os
import shutil
import statistics
import sys
import tempfile
import time

from bench_matchers import same_as_the_model  # (this folder: every map and the result)

from trinocular.hdl.config import StereoConfig
from trinocular.sim import api
from trinocular.sim.flows.export import to_verilog, with_memory_files
from trinocular.sim.gateware import verilated
from trinocular.sim.scenes import SceneSpec, render_scene

#: Each form: its memories in files, and whether the cache holds the runtime's objects.
FORMS = {"words": (False, False), "files": (True, False), "files, runtime cached": (True, True)}


def build_and_run(config, images, memory_files, runtime_cached):
    """Build ``config``'s harness in a new cache (with the runtime's objects compiled there
    first, untimed, if ``runtime_cached``), and run ``images`` through it. Returns
    ``(build seconds, the run's result)``."""
    with tempfile.TemporaryDirectory(prefix="bench-builds-") as cache:
        os.environ["TRINOCULAR_CACHE"] = cache
        verilated.MEMORY_FILES = memory_files
        try:
            if runtime_cached:
                binary, _ = verilated.build(config, quiet=True)
                shutil.rmtree(binary.parent)
            start = time.perf_counter()
            verilated.build(config, quiet=True)
            seconds = time.perf_counter() - start
            result = api.run(config, *images, backend="verilator")
        finally:
            verilated.MEMORY_FILES = True
            del os.environ["TRINOCULAR_CACHE"]
    return seconds, result


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--width", type=int, default=256, help="frame width (default 256)")
    parser.add_argument("--height", type=int, default=256, help="frame height (default 256)")
    parser.add_argument("--max-disparity", type=int, default=96, help="Dmax (default 96)")
    parser.add_argument("--repeats", type=int, default=1,
                        help="builds of each form (default %(default)s)")
    args = parser.parse_args(argv)
    if args.repeats < 1:
        parser.error("--repeats must be at least 1")

    config = StereoConfig(width=args.width, height=args.height, max_disparity=args.max_disparity)
    scene = render_scene(config, SceneSpec(lead_distance_m=20.0, seed=3))
    images = (scene.left, scene.center, scene.right)
    reference = api.run(config, *images, backend="numpy")

    start = time.perf_counter()
    probe = verilated.Probe(config)
    text = to_verilog(probe, verilated.TOP, ports=probe.ports())
    export = time.perf_counter() - start
    converted, files = with_memory_files(text)
    words = sum(contents.count("\n") for contents in files.values())
    print(f"export: {export:.1f} s; {len(files)} memories, {words} words; Verilog "
          f"{len(text) / 1e6:.1f} MB as words, {len(converted) / 1e6:.1f} MB with files",
          file=sys.stderr)

    seconds = {form: [] for form in FORMS}
    exact = {form: True for form in FORMS}
    for repeat in range(args.repeats):
        for form, (memory_files, runtime_cached) in FORMS.items():
            print(f"repeat {repeat + 1}/{args.repeats}: building, {form}",
                  file=sys.stderr, flush=True)
            took, result = build_and_run(config, images, memory_files, runtime_cached)
            seconds[form].append(took)
            exact[form] &= same_as_the_model(result, reference)

    print(f"{config.width}x{config.height}, Dmax {config.max_disparity}: median of "
          f"{args.repeats} build(s) of each form (export included)")
    first = statistics.median(seconds["words"])
    for form in FORMS:
        median = statistics.median(seconds[form])
        print(f"  {form:22} {median:6.1f} s  {median / first:5.2f} of the first   every map "
              f"{'equals' if exact[form] else 'DIFFERS from'} the model's")
    return 0 if all(exact.values()) else 1


if __name__ == "__main__":
    sys.exit(main())
