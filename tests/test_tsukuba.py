"""Accuracy on real images: the Tsukuba triplet col2/col3/col4, 256 × 256 window.

Data: D. Scharstein and R. Szeliski, "A taxonomy and evaluation of dense two-frame stereo
correspondence algorithms", IJCV 47(1/2/3):7–42, 2002; images from the University of Tsukuba
multiview database (Nakamura, Ohta et al.). Ground truth in 1/16 px, 0 = unknown.

The floors below are the measured fractions less a small margin; the measurements and what
they mean are in docs/model.md ("Accuracy on Tsukuba").
"""

import numpy as np
import pytest

from trinocular.hdl.config import StereoConfig
from trinocular.sim import api


def accuracy(result, truth):
    disparity = result.maps["disparity"]
    known = truth > 0
    matched = (disparity >= 0) & known
    single = matched & ~result.maps["multi"]
    good = np.abs(disparity - truth) <= 1
    return matched.sum(), good[matched].mean(), single.sum(), good[single].mean()


@pytest.mark.parametrize("max_disparity, floor_all, floor_single", [
    (96, 0.28, 0.42),     # measured 0.302 and 0.454: the default configuration
    (16, 0.60, 0.66),     # measured 0.626 and 0.690: Dmax fitted to the scene's 5…14 px
])
def test_fraction_within_one_pixel(tsukuba, max_disparity, floor_all, floor_single):
    left, center, right, truth = tsukuba
    config = StereoConfig(max_disparity=max_disparity)
    result = api.run(config, left, center, right)
    n_all, acc_all, n_single, acc_single = accuracy(result, truth)
    print(f"Tsukuba col2/3/4, Dmax {max_disparity}: {n_all} matched pixels with ground truth, "
          f"{acc_all:.3f} within 1 px; {n_single} single-match, {acc_single:.3f} within 1 px")
    assert n_all > 3000
    assert acc_all >= floor_all
    assert acc_single >= floor_single


def test_the_accuracy_figure_can_fail(tsukuba):
    # A wrong ground truth (shifted by 3 px) must drive the same figure far below the floor.
    left, center, right, truth = tsukuba
    result = api.run(StereoConfig(max_disparity=16), left, center, right)
    shifted = np.where(truth > 0, truth + 3, 0)
    assert accuracy(result, shifted)[1] < 0.2
