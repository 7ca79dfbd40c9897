"""PostFilter: histogram (ROI, lateral gate), ±w window, threshold, nearest peak, distance."""

import numpy as np
import pytest

from trinocular.hdl.post_filter import PostFilter
from trinocular.hdl.tables import distance_table
from trinocular.sim import model
from trinocular.sim.drive import run_post_filter

from conftest import SMALL, SMALL_PAPER

#: Bins of whole pixels (the paper's rule), so that a bin is the disparity it counts.
UNGATED = SMALL_PAPER.replace(lane_half_width_m=None)


def expected(config, d_map):
    hist = model.histogram(d_map, config)
    peak = model.nearest_peak(hist, model.window_histogram(hist, config), config)
    cm = int(distance_table(config)[peak.disparity]) if peak.found else 0
    return {"nearest_disparity": peak.disparity, "found": peak.found,
            "peak_count": peak.peak_count, "distance_cm": cm}, hist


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
    for d_map, (result, hist, cycles) in zip(d_maps, runs):
        want, want_hist = expected(config, d_map)
        assert result == want
        np.testing.assert_array_equal(hist, want_hist)
        assert cycles <= dut.max_cycles_to_done
    return [r for r, _, _ in runs]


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
    ((result, _, cycles),) = run_post_filter(config, [with_histogram(counts, config)])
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
