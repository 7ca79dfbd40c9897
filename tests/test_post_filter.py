"""PostFilter: histogram (ROI, lateral gate), ±w window, threshold, nearest peak, distance."""

import numpy as np
import pytest

from trinocular.hdl.post_filter import PostFilter
from trinocular.hdl.tables import distance_table, object_rows_table, road_row_table
from trinocular.sim import model
from trinocular.sim.drive import run_post_filter

from conftest import SMALL, SMALL_PAPER

#: Bins of whole pixels (the paper's rule), so that a bin is the disparity it counts.
UNGATED = SMALL_PAPER.replace(lane_half_width_m=None)


def expected(config, d_map):
    extents = {}
    hist, _, peak = model.post_filter(d_map, config, extents)
    cm = int(distance_table(config)[peak.disparity]) if peak.found else 0
    return {"nearest_disparity": peak.disparity, "found": peak.found,
            "peak_count": peak.peak_count, "distance_cm": cm}, hist, extents


def with_histogram(counts, config=UNGATED, seed=0):
    """A D map holding ``counts[d]`` pixels of disparity ``d`` at random places."""
    rng = np.random.default_rng(seed)
    flat = np.full(config.width * config.height, -1, dtype=np.int64)
    values = np.repeat(np.arange(len(counts)), counts)
    flat[rng.choice(flat.size, size=values.size, replace=False)] = values
    return flat.reshape(config.height, config.width)


def check(config, d_maps):
    runs = run_post_filter(config, d_maps)
    assert len(runs) == len(d_maps)
    dut = PostFilter(config)
    for d_map, (result, hist, cycles, extents) in zip(d_maps, runs):
        want, want_hist, want_extents = expected(config, d_map)
        assert result == want
        np.testing.assert_array_equal(hist, want_hist)
        assert extents.keys() == want_extents.keys()
        for name, values in want_extents.items():
            np.testing.assert_array_equal(extents[name], values, err_msg=name)
        assert cycles <= dut.max_cycles_to_done
    return [r for r, _, _, _ in runs]


@pytest.mark.parametrize("config", [
    SMALL,
    SMALL_PAPER,
    SMALL.replace(histogram_window=0, histogram_threshold=4),
    SMALL.replace(histogram_window=2, min_disparity=0, histogram_threshold=20),
    UNGATED.replace(roi=(4, 2, 28, 20), histogram_threshold=6),
], ids=["default", "paper", "w0", "w2-dmin0", "roi"])
def test_equals_the_model_on_random_maps(config):
    rng = np.random.default_rng(config.histogram_window + config.histogram_threshold)
    maps = []
    for _ in range(4):
        weights = rng.random(config.disparities) ** 3     # uneven: real peaks
        d = rng.choice(config.disparities, size=(config.height, config.width),
                       p=weights / weights.sum())
        maps.append(np.where(rng.random(d.shape) < 0.4, d, -1))
    results = check(config, maps)
    assert any(r["found"] for r in results)


def test_the_nearer_of_two_peaks_wins():
    counts = [0, 0, 30, 0, 0, 20, 0, 0, 0]
    (result,) = check(UNGATED, [with_histogram(counts)])
    assert result["found"] and result["nearest_disparity"] == 5


def test_a_plateau_goes_to_its_nearest_bin():
    counts = [0, 0, 0, 10, 10, 10, 10, 0, 0]
    (result,) = check(UNGATED.replace(histogram_threshold=5), [with_histogram(counts)])
    # Hw = 20, 30, 30, 20 at d = 3 … 6: the peak is d* = 5 (the nearer of the equal pair), and
    # its window 4 … 6 holds three equal bins, of which the nearest is reported.
    assert result["nearest_disparity"] == 6 and result["peak_count"] == 30


def test_location_is_the_largest_bin_of_the_window():
    counts = [0, 0, 0, 0, 0, 0, 9, 17, 164]     # docs/model.md: Hw peaks at 7, the object is 8
    (result,) = check(UNGATED, [with_histogram(counts)])
    assert result["nearest_disparity"] == 8 and result["peak_count"] == 9 + 17 + 164


def test_nothing_found_below_the_threshold_and_in_an_empty_map():
    results = check(UNGATED, [with_histogram([0, 0, 3, 4, 3, 0, 0, 2, 1]),
                              np.full((SMALL.height, SMALL.width), -1)])
    assert results == [{"nearest_disparity": 0, "found": False, "peak_count": 0,
                        "distance_cm": 0}] * 2


@pytest.mark.parametrize("window", [0, 1, 3])
def test_the_slowest_result_is_within_the_documented_bound(window):
    # The longest path: a peak within w of min_disparity (a long scan, then a whole window).
    config = UNGATED.replace(histogram_window=window, histogram_threshold=5)
    counts = [0] * (config.max_disparity + 1)
    counts[config.min_disparity] = 30
    counts[config.min_disparity + window] += 1
    ((result, _, cycles, _),) = run_post_filter(config, [with_histogram(counts, config)])
    assert result["found"] and result["nearest_disparity"] == config.min_disparity
    assert cycles == PostFilter(config).max_cycles_to_done


def test_the_lateral_gate_drops_pixels_beside_the_lane():
    # A post 12 px from the image centre at d = 2 is 1.8 m beside the axis: not counted.
    d_map = np.full((SMALL.height, SMALL.width), -1)
    d_map[:, 3] = 2
    (result,) = check(SMALL_PAPER, [d_map])
    assert not result["found"]
    (result,) = check(UNGATED, [d_map])
    assert result["found"] and result["nearest_disparity"] == 2


def test_config_is_checked():
    with pytest.raises(TypeError, match=r"^Configuration must be a StereoConfig, not None$"):
        PostFilter(None)


# --- the geometry check (docs/model.md §3.1) ---------------------------------------------------

#: 32 × 24 with a focal length that puts the road 16 rows below the centre at d = 4 and an
#: object of 0.5 m at 7 rows (d / B = 13.3 rows a metre).
GEOMETRY = SMALL.replace(min_object_height_m=0.5, road_tolerance_m=0.5, camera_height_m=0.6,
                         lane_half_width_m=None, histogram_threshold=6)


def standing_map(config, d_map, step, rows, columns):
    """``d_map`` with pixels of ``step`` at every row of ``rows`` in ``columns``."""
    d_map = d_map.copy()
    for y in rows:
        d_map[y, columns] = step
    return d_map


def test_the_geometry_check_passes_over_a_phantom_for_the_object_behind_it():
    config = GEOMETRY
    empty = np.full((config.height, config.width), -1)
    road = model.standing(np.ones(config.disparities, int), np.zeros(config.disparities, int),
                          np.zeros(config.disparities, int), config)
    assert not road.any()                   # a single row spans nothing
    need, floor = object_rows_table(config)[8], road_row_table(config)[8]
    # An object at step 8 (4 px): rows down to the road, tall enough; a nearer phantom at
    # step 14 in three rows near the horizon, with more pixels.
    obj = standing_map(config, empty, 8, range(floor - need, floor + 1), [10, 11])
    both = standing_map(config, obj, 14, range(10, 13), range(4, 14))
    results = check(config, [obj, both])
    assert [r["nearest_disparity"] for r in results] == [8, 8]
    # Without the check the phantom wins.
    plain = config.replace(min_object_height_m=None)
    assert check(plain, [both])[0]["nearest_disparity"] == 14
    # One row short of the height, or lifted one row off the road: not an object.
    short = standing_map(config, empty, 8, range(floor - need + 1, floor + 1), [10, 11])
    lifted = standing_map(config, empty, 8, range(floor - need - 1, floor), [10, 11])
    assert [r["found"] for r in check(config, [short, lifted])] == [False, False]


@pytest.mark.parametrize("seed", [1, 2, 3])
def test_the_geometry_check_equals_the_model_on_random_maps(seed):
    # Random maps whose bins hold pixels in random row bands, half of them down to the last
    # rows: some stand, some do not; the extents of every bin, the histogram and the result
    # are compared.
    config = GEOMETRY.replace(histogram_threshold=3 + seed)
    rng = np.random.default_rng(seed)
    maps = []
    for _ in range(4):
        d_map = np.full((config.height, config.width), -1)
        for step in rng.choice(config.disparities, 6, replace=False):
            y1 = config.height - int(rng.integers(0, 3)) if rng.random() < 0.5 else int(
                rng.integers(2, config.height))
            y0 = int(rng.integers(0, y1 - 1))
            cols = rng.choice(config.width, int(rng.integers(1, 5)), replace=False)
            for y in range(y0, y1):
                d_map[y, cols] = step
        maps.append(d_map)
    results = check(config, maps)
    plain = check(config.replace(min_object_height_m=None), maps)
    assert any(r["found"] for r in results)
    assert results != plain                 # the check changed some result
