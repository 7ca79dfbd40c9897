"""Per-pixel rules side by side on Tsukuba: the paper's largest step, with whole and with half
pixels, and the support rule (`trinocular.sim.model.match_support`, docs/model.md §2.2).

    python scripts/pixel_rules.py

For each triplet (col2/3/4 and the wider col1/3/5) and Dmax, the fraction of matched pixels within
1 px of the ground truth and the number of matched pixels with known truth, as
`trinocular evaluate` scores them (`trinocular.sim.analysis.cases.accuracy`); the model's feature
maps are computed once per triplet and rule and shared. A few seconds a triplet.
"""

import time

from trinocular.hdl.config import StereoConfig
from trinocular.sim import model
from trinocular.sim.analysis.cases import accuracy
from trinocular.sim.scenes.tsukuba import load, triplet

PAPER = StereoConfig.preset("paper")
HALF = StereoConfig.preset("half")


def rows():
    views = load()
    for step, name in ((1, "col2/3/4"), (2, "col1/3/5")):
        *images, truth = triplet(views, step)
        for dmax in (96, 16 * step):
            line = {"triplet": name, "Dmax": dmax}
            for label, base, support in (("paper", PAPER, False), ("half", HALF, False),
                                         ("half + support", HALF, True)):
                config = base.replace(max_disparity=dmax)
                start = time.perf_counter()
                f = {camera: model.features(image, config)
                     for camera, image in zip(model.CAMERAS, images)}
                if support:
                    disparity, _ = model.match_support(f["right"], f["center"], f["left"],
                                                       config)
                else:
                    pairs = {c: (f[c]["segments_pos"], f[c]["segments_neg"]) for c in f}
                    disparity, _ = model.match(pairs["right"], pairs["center"], pairs["left"],
                                               config)
                fraction, pixels = accuracy(disparity / config.steps_per_pixel, truth)
                line[label] = (fraction, pixels, time.perf_counter() - start)
            yield line


def main():
    labels = ("paper", "half", "half + support")
    print("| triplet | Dmax | " + " | ".join(f"{name}: within 1 px (pixels)" for name in labels)
          + " |")
    print("|---|---|" + "---|" * len(labels))
    for line in rows():
        cells = [f"{line[name][0]:.3f} ({line[name][1]})" for name in labels]
        print(f"| {line['triplet']} | {line['Dmax']} | " + " | ".join(cells) + " |", flush=True)


if __name__ == "__main__":
    main()
