"""Lookup tables: the PROM address, the gradient PROMs, distance, lateral gate, geometry rows."""

from fractions import Fraction

import numpy as np
import pytest

from trinocular.hdl.config import StereoConfig
from trinocular.hdl.tables import (
    DISTANCE_BITS,
    GRADIENT_MAX,
    PROM_DEPTH,
    distance_table,
    gradient_table,
    head_row_table,
    lateral_limit_table,
    prom_address,
    road_row_table,
    sobel_table,
)

SMALL = StereoConfig.preset("half", width=32, height=24, max_disparity=8)  # steps 0 … 16
PAPER = SMALL.replace(half_disparities=False)                        # whole pixels: steps 0 … 8
#: The small frame with the geometry check: B 0.3 m, camera 1.2 m, so d / B = 10/3 · d rows per
#: metre, cy = 11.5 and the road row 11.5 + 4·d (in the frame up to d = 2.875 px, step 5).
GEOMETRY = SMALL.replace(min_object_height_m=0.5)


def columns(left, right):
    """The PROM address of 7-bit column sums ``l`` and ``r``, by hand: ``l · 128 + r``."""
    return left * 128 + right


# --- prom_address ----------------------------------------------------------------------------


def test_prom_address_takes_the_upper_seven_bits_of_each_sum():
    assert prom_address(0, 0) == 0
    assert prom_address(7, 7) == 0                  # the lower 3 bits are dropped
    assert prom_address(8, 0) == 128
    assert prom_address(0, 8) == 1
    assert prom_address(1020, 1020) == PROM_DEPTH - 1
    assert prom_address(1020, 0) == 127 * 128
    assert prom_address(100, 900) == 12 * 128 + 112


def test_prom_address_on_arrays_matches_integers():
    rng = np.random.default_rng(1)
    ls, rs = rng.integers(0, 1021, 500), rng.integers(0, 1021, 500)
    got = prom_address(ls, rs)
    assert got.tolist() == [columns(int(a) // 8, int(b) // 8) for a, b in zip(ls, rs)]
    assert got.min() >= 0 and got.max() < PROM_DEPTH


# --- gradient_table and sobel_table ---------------------------------------------------------


def expected_gradient(config):
    """The docstring of gradient_table, word by word, in Python integers."""
    scale, dark = config.ratio_scale, config.dark_level
    out = []
    for a in range(PROM_DEPTH):
        left, right = a // 128, a % 128
        hi, lo = max(left, right), min(left, right)
        if hi >= dark:
            magnitude = scale * (hi - lo) * 2 // (2 * lo + 1)
        else:
            magnitude = scale * (hi - lo) // dark
        magnitude = min(magnitude, 63)
        out.append(magnitude if right > left else -magnitude)
    return out


def grid(table):
    """A PROM as a 128 × 128 array, ``[l, r]``."""
    return np.asarray(table).reshape(128, 128)


@pytest.mark.parametrize("make", [gradient_table, sobel_table])
def test_prom_words_are_signed_7_bit(make):
    table = make(SMALL)
    assert table.shape == (PROM_DEPTH,) and table.dtype == np.int8
    assert table.min() == -GRADIENT_MAX and table.max() == GRADIENT_MAX   # −64 never used


@pytest.mark.parametrize("make", [gradient_table, sobel_table])
def test_sign_is_the_edge_polarity(make):
    g = grid(make(SMALL)).astype(int)
    left, right = np.indices((128, 128))
    assert (g[right > left] >= 0).all()        # intensity rises left to right: positive
    assert (g[right < left] <= 0).all()        # falls: negative
    assert (np.diagonal(g) == 0).all()         # equal sums: no edge
    assert (g == -g.T).all()                   # swapping the two sums flips the sign only
    assert (g[right > left] > 0).any() and (g[right < left] < 0).any()


@pytest.mark.parametrize("changes", [{}, {"dark_level": 20}, {"ratio_scale": 5},
                                     {"dark_level": 1, "ratio_scale": 100}])
def test_gradient_table_is_the_documented_formula(changes):
    config = SMALL.replace(**changes)
    assert gradient_table(config).tolist() == expected_gradient(config)


def test_gradient_table_hand_computed_words():
    # Defaults: ratio_scale 32, dark_level 8.
    table = gradient_table(SMALL)
    assert table[columns(0, 1)] == 4          # dark: 32 · 1 // 8
    assert table[columns(1, 0)] == -4
    assert table[columns(7, 0)] == -28        # dark: 32 · 7 // 8, falling
    assert table[columns(0, 8)] == 63         # bright (hi = 8): 32 · 8 · 2 // 1 = 512, saturated
    assert table[columns(10, 12)] == 6        # bright: 32 · 2 · 2 // 21 = 128 // 21
    assert table[columns(100, 127)] == 8      # bright: 32 · 27 · 2 // 201 = 1728 // 201
    assert table[columns(65, 64)] == 0        # bright: 64 // 129, a 1.6 % step is no edge
    assert table[columns(50, 50)] == 0


def test_dark_region_is_a_difference_over_dark_level():
    # Both sums below dark_level: the magnitude depends on the difference alone.
    config = SMALL.replace(dark_level=20)
    g = grid(gradient_table(config)).astype(int)
    for lo in range(20):
        for hi in range(lo, 20):
            assert g[lo, hi] == min(32 * (hi - lo) // 20, 63)
    assert g[10, 15] == 8                                # dark: 32 · 5 // 20
    assert grid(gradient_table(SMALL))[10, 15] == 15     # bright with dark_level 8: 320 // 21
    # Sobel-Ratio above it: the same difference counts for less on a brighter background.
    assert g[10, 20] > g[40, 50] > g[100, 110]


def test_gradient_magnitude_grows_with_the_brighter_sum():
    g = np.abs(grid(gradient_table(SMALL)).astype(int))
    for lo in range(128):
        row = g[lo, lo:]
        assert (np.diff(row) >= 0).all()


def test_sobel_table_is_four_times_the_difference():
    g = grid(sobel_table(SMALL)).astype(int)
    left, right = np.indices((128, 128))
    np.testing.assert_array_equal(g, np.sign(right - left) *
                                  np.minimum(4 * np.abs(right - left), 63))
    assert g[0, 15] == 60 and g[0, 16] == 63 and g[16, 0] == -63 and g[3, 4] == 4
    # The scale makes an 8-level step give ratio_scale.
    assert grid(sobel_table(SMALL.replace(ratio_scale=7)))[20, 28] == 7


# --- distance_table --------------------------------------------------------------------------


def exact_cm(config, step):
    """``100 · f · B / d``, d = step / steps_per_pixel, exact from the decimal parameters."""
    f, b = Fraction(str(config.focal_px)), Fraction(str(config.baseline_m))
    return 100 * f * b * config.steps_per_pixel / step


def test_distance_table_hand_computed():
    # f · B = 640 · 0.3 = 192 m·px.
    half = distance_table(SMALL)
    assert len(half) == 17
    assert half[[0, 1, 2, 3, 7, 16]].tolist() == [0, 38400, 19200, 12800, 5486, 2400]
    paper = distance_table(PAPER)
    assert len(paper) == 9
    assert paper[[0, 1, 2, 3, 7, 8]].tolist() == [0, 19200, 9600, 6400, 2743, 2400]


@pytest.mark.parametrize("config", [SMALL, PAPER, StereoConfig(),
                                    SMALL.replace(focal_px=517.3, baseline_m=0.21)])
def test_distance_table_is_rounded_and_in_half_pixel_steps(config):
    table = distance_table(config)
    assert len(table) == config.disparities and np.issubdtype(table.dtype, np.integer)
    assert table[0] == 0
    for step in range(1, config.disparities):
        assert abs(table[step] - exact_cm(config, step)) <= Fraction(1, 2)
    assert table.min() >= 0 and table.max() < 1 << DISTANCE_BITS
    if config.half_disparities:
        whole = distance_table(config.replace(half_disparities=False))
        np.testing.assert_array_equal(table[::2], whole)


def test_distance_table_saturates_to_16_bits():
    # f · B = 2000 m·px: 200000 cm at one pixel, 400000 / step with half pixels.
    table = distance_table(SMALL.replace(focal_px=4000.0, baseline_m=0.5))
    assert table[:9].tolist() == [0] + [65535] * 6 + [57143, 50000]


# --- lateral_limit_table ---------------------------------------------------------------------


def test_lateral_limit_hand_computed():
    # 2 · L · d / B with L 1.5, B 0.3: 10 · d, i.e. 5 per half-pixel step; capped at 2W = 64.
    assert lateral_limit_table(SMALL).tolist() == [5 * s for s in range(13)] + [64] * 4
    assert lateral_limit_table(PAPER).tolist() == [10 * s for s in range(7)] + [64] * 2
    # L 1.1: 3.67 per step, floored.
    assert lateral_limit_table(SMALL.replace(lane_half_width_m=1.1))[:4].tolist() == [0, 3, 7, 11]


@pytest.mark.parametrize("config", [SMALL, PAPER, SMALL.replace(lane_half_width_m=0.4),
                                    StereoConfig(lane_half_width_m=1.1)])
def test_lateral_limit_admits_exactly_the_lane(config):
    table = lateral_limit_table(config)
    x = np.arange(config.width)
    cx = (config.width - 1) / 2
    for step in range(1, config.disparities):
        d = step / config.steps_per_pixel
        lateral = np.abs(x - cx) * config.baseline_m / d         # metres beside the axis
        admitted = np.abs(2 * x - (config.width - 1)) <= table[step]
        np.testing.assert_array_equal(admitted, lateral <= config.lane_half_width_m + 1e-9)


def test_no_lateral_gate_admits_the_whole_row():
    config = SMALL.replace(lane_half_width_m=None)
    table = lateral_limit_table(config)
    assert table.tolist() == [2 * config.width] * config.disparities
    assert (table >= config.width - 1).all()     # |2x − (W − 1)| is at most W − 1


# --- road_row_table and head_row_table -------------------------------------------------------


@pytest.mark.parametrize("make", [road_row_table, head_row_table])
def test_geometry_tables_are_zero_without_the_check(make):
    for config in (SMALL, PAPER, SMALL.replace(near_tolerance_m=2.0)):
        table = make(config)
        assert table.tolist() == [0] * config.disparities


def test_geometry_tables_hand_computed():
    # cy 11.5, d / B = 10/3 · d; road row 11.5 + 4 d, in the frame up to step 5 (d = 2.5).
    road, head = road_row_table(GEOMETRY), head_row_table(GEOMETRY)
    assert len(road) == len(head) == 17
    # In the frame: ceil(11.5 + 4 d − 0.3 · 10/3 · d) = ceil(11.5 + 3 d).
    assert road[[0, 1, 2, 4]].tolist() == [12, 13, 15, 18]
    # Below the frame: min(ceil(23 − d), ceil(11.5 + 4 d − 3 d)) = min(ceil(23 − d),
    # ceil(11.5 + d)): step 6 (d 3) 15 by the near tolerance, step 12 (d 6) 17 and step 16
    # (d 8) 15 by the last row.
    assert road[[6, 10, 11, 12, 16]].tolist() == [15, 17, 17, 17, 15]
    # floor(11.5 + (1.2 − 0.5) · 10/3 · d), clipped to 23 from step 10 (d 5: 23.17).
    assert head[[0, 1, 2, 4, 6, 8, 10, 16]].tolist() == [11, 12, 13, 16, 18, 20, 23, 23]


def test_near_tolerance_only_moves_bins_whose_road_is_below_the_frame():
    base = road_row_table(GEOMETRY)
    tight = road_row_table(GEOMETRY.replace(near_tolerance_m=0.05))
    loose = road_row_table(GEOMETRY.replace(near_tolerance_m=0.5))
    wide = road_row_table(GEOMETRY.replace(near_tolerance_m=5.0))
    assert (tight[:6] == base[:6]).all() and (loose[:6] == base[:6]).all()
    assert (wide[:6] == base[:6]).all()
    # Almost no near tolerance: only the last row's rule, ceil(23 − 0.3 · 10/3 · d) = 23 − d.
    assert tight[6:].tolist() == [int(np.ceil(23 - s / 2)) for s in range(6, 17)]
    assert loose[6] == 19                    # min(20, ceil(23.5 − 0.5 · 10)) = 19
    assert wide[6:].tolist() == [0] * 11     # the road far below: every row is near enough
    assert (base[6:] <= tight[6:]).all() and (base[6:12] < tight[6:12]).all()


@pytest.mark.parametrize("config", [
    GEOMETRY, PAPER.replace(min_object_height_m=0.5),
    GEOMETRY.replace(min_object_height_m=0.9, road_tolerance_m=0.45, near_tolerance_m=0.6),
    StereoConfig.preset("geometry"),
    StereoConfig.preset("robust", camera_height_m=1.7, baseline_m=0.2, focal_px=500.0),
])
def test_geometry_tables_classify_rows_by_their_height_above_the_road(config):
    # A pixel of bin d in row y lies camera_height − (y − cy) · B / d above the road.
    road, head = road_row_table(config), head_row_table(config)
    h, rows = config.height, np.arange(config.height)
    cy, eps = (h - 1) / 2, 1e-9
    assert road.dtype == head.dtype and np.issubdtype(road.dtype, np.integer)
    assert road.min() >= 0 and road.max() <= h - 1 and head.min() >= 0 and head.max() <= h - 1
    for step in range(1, config.disparities):
        d = step / config.steps_per_pixel
        metres_per_row = config.baseline_m / d
        height = config.camera_height_m - (rows - cy) * metres_per_row
        y_road = cy + config.camera_height_m / metres_per_row
        is_head = rows <= head[step]
        is_foot = rows >= road[step]
        np.testing.assert_array_equal(is_head, height >= config.min_object_height_m - eps)
        if y_road <= h - 1:
            feet = height <= config.road_tolerance_m + eps
        else:
            above_last_row = (h - 1 - rows) * metres_per_row
            feet = ((height <= config.near_tolerance_m + eps) |
                    (above_last_row <= config.road_tolerance_m + eps))
        np.testing.assert_array_equal(is_foot, feet, err_msg=f"step {step}")


def test_geometry_tables_are_monotonic_where_the_geometry_is():
    road, head = road_row_table(GEOMETRY), head_row_table(GEOMETRY)
    # Nearer (larger d): the head row moves down the frame, as does the road row while the road
    # is in the frame (cy + (camera_height − road_tolerance) · d / B).
    assert (np.diff(head) >= 0).all() and head[-1] == GEOMETRY.height - 1
    assert (np.diff(road[:6]) >= 0).all()
    # Objects taller than the camera: the head row moves up as d grows, and clips at −1.
    tall = head_row_table(GEOMETRY.replace(min_object_height_m=2.0))
    assert (np.diff(tall) <= 0).all()
    # floor(11.5 − 0.8 · 10/3 · d): d 1 → 8, d 4 → 0 (0.83), d 4.5 → −0.5, clipped to −1:
    # where no row is 2 m up, no pixel is a head pixel.
    assert tall[[0, 2, 8, 9, 16]].tolist() == [11, 8, 0, -1, -1]


def test_half_pixel_steps_are_half_the_whole_pixel_steps():
    paper = PAPER.replace(min_object_height_m=0.5)
    for make in (road_row_table, head_row_table, lateral_limit_table):
        np.testing.assert_array_equal(make(GEOMETRY)[::2], make(paper))
