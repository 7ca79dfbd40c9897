"""Accuracy on real images: the Tsukuba triplet col2/col3/col4, 256 × 256 window.

Data: D. Scharstein and R. Szeliski, "A taxonomy and evaluation of dense two-frame stereo
correspondence algorithms", IJCV 47(1/2/3):7–42, 2002; images from the University of Tsukuba
multiview database (Nakamura, Ohta et al.). Ground truth in 1/16 px, 0 = unknown.

The floors below are the measured fractions less a small margin; the measurements and what
they mean are in docs/model.md ("Accuracy on Tsukuba").
"""

import cv2
import numpy as np
import pytest

from trinocular.hdl.config import StereoConfig
from trinocular.sim import api
from trinocular.sim.scenes import tsukuba


def accuracy(result, truth):
    disparity = result.maps["disparity"]                 # steps
    known = truth > 0
    matched = (disparity >= 0) & known
    single = matched & ~result.maps["multi"]
    good = np.abs(result.config.disparity_px(disparity.astype(float)) - truth) <= 1
    return matched.sum(), good[matched].mean(), single.sum(), good[single].mean()


@pytest.mark.parametrize("preset, max_disparity, floor_all, floor_single", [
    ("half", 96, 0.25, 0.50),    # measured 0.266 and 0.523: the default configuration
    ("half", 16, 0.53, 0.66),    # measured 0.553 and 0.680: Dmax fitted to the scene's 5…14 px
    ("paper", 96, 0.28, 0.42),   # measured 0.302 and 0.454
    ("paper", 16, 0.60, 0.66),   # measured 0.626 and 0.690
])
def test_fraction_within_one_pixel(tsukuba, preset, max_disparity, floor_all, floor_single):
    left, center, right, truth = tsukuba
    config = StereoConfig.preset(preset, max_disparity=max_disparity)
    result = api.run(config, left, center, right)
    n_all, acc_all, n_single, acc_single = accuracy(result, truth)
    print(f"Tsukuba col2/3/4, {preset}, Dmax {max_disparity}: {n_all} matched pixels with "
          f"ground truth, {acc_all:.3f} within 1 px; {n_single} single-match, {acc_single:.3f} "
          "within 1 px")
    assert n_all > 3000
    assert acc_all >= floor_all
    assert acc_single >= floor_single


def test_the_accuracy_figure_can_fail(tsukuba):
    # A wrong ground truth (shifted by 3 px) must drive the same figure far below the floor.
    left, center, right, truth = tsukuba
    result = api.run(StereoConfig(max_disparity=16), left, center, right)
    shifted = np.where(truth > 0, truth + 3, 0)
    assert accuracy(result, shifted)[1] < 0.2


def test_the_package_carries_the_set():
    # A clone or an installed package has the images: nothing outside it is read.
    folder = tsukuba.shipped_folder()
    views = tsukuba.load(folder)
    assert sorted(views, key=str) == [1, 2, 3, 4, 5, "truth"]
    for key, image in views.items():
        assert image.shape == (256, 256) and image.dtype == np.uint8, key
    truth = views["truth"]
    # Disparities 5…14 px (in 1/16 px) where known; the window lies inside the unknown frame.
    assert 5 * 16 <= truth[truth > 0].min() and truth.max() <= 14 * 16
    assert (truth > 0).mean() > 0.95
    assert "Scharstein" in (folder / "README.md").read_text()


def test_the_views_are_a_rectified_triplet():
    # The geometry the triplets rely on: col2 at x + d, col4 at x − d, col1 and col5 at ±2d.
    # Each view, shifted back by the ground truth, agrees with the centre far better than
    # unshifted (a wrong direction or step would not).
    views = tsukuba.load()
    center = views[3].astype(np.int16)
    disparity = np.rint(views["truth"] / 16).astype(int)
    ys, xs = np.nonzero(disparity > 0)
    inside = (xs >= 40) & (xs < 216)
    ys, xs, d = ys[inside], xs[inside], disparity[ys[inside], xs[inside]]
    for view, shift in ((2, 1), (4, -1), (1, 2), (5, -2)):
        image = views[view].astype(np.int16)
        warped = np.abs(image[ys, xs + shift * d] - center[ys, xs]).mean()
        unshifted = np.abs(image[ys, xs] - center[ys, xs]).mean()
        assert warped < 0.5 * unshifted, (view, warped, unshifted)


def test_a_folder_of_the_distributed_files_gives_the_same_pixels(tmp_path):
    # The distributed set is RGB PPM views and a PGM truth; gray written as RGB converts back
    # to the same gray (the weights sum to one).
    shipped = tsukuba.load()
    for key, path in tsukuba.files(tsukuba.shipped_folder()).items():
        image = cv2.imread(str(path), cv2.IMREAD_UNCHANGED)
        if key == "truth":
            cv2.imwrite(str(tmp_path / "truedisp.row3.col3.pgm"), image)
        else:
            cv2.imwrite(str(tmp_path / path.with_suffix(".ppm").name),
                        cv2.cvtColor(image, cv2.COLOR_GRAY2BGR))
    assert tsukuba.is_set(tmp_path)
    assert {p.suffix for p in tsukuba.files(tmp_path).values()} == {".ppm", ".pgm"}
    loaded = tsukuba.load(tmp_path)
    for key in shipped:
        np.testing.assert_array_equal(loaded[key], shipped[key], err_msg=str(key))


def test_an_empty_folder_is_no_set(tmp_path):
    assert not tsukuba.is_set(tmp_path)
    assert tsukuba.files(tmp_path)["truth"] == tmp_path / "truedisp.row3.col3.png"
