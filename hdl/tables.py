"""Lookup tables that describe the hardware: the 16K × 7 gradient PROM and the distance table.

The numpy model (`trinocular.sim.model`) and the gateware (`trinocular.hdl`) both take their
tables from these functions, so the PROM the gateware elaborates and the table the model indexes
are the same numbers.
"""

import numpy as np

__all__ = [
    "SUM_BITS", "ADDRESS_BITS", "PROM_DEPTH", "GRADIENT_BITS", "GRADIENT_MAX",
    "DISTANCE_BITS", "prom_address", "gradient_table", "sobel_table", "distance_table",
    "lateral_limit_table", "head_row_table", "road_row_table", "SUPPORT_MAX",
]

#: Bits of a column sum ``NW + 2W + SW`` of 8-bit pixels (at most 1020).
SUM_BITS = 10
#: The upper 7 bits of each of the two column sums form the PROM address (§4.2).
ADDRESS_BITS = 14
#: Words in the gradient PROM: "a 16K x 7-bit PROM" (§4.2).
PROM_DEPTH = 1 << ADDRESS_BITS
#: Bits of a PROM word: a signed gradient, its sign the edge polarity.
GRADIENT_BITS = 7
#: Largest gradient magnitude a PROM word holds (−63 … 63; −64 is never used).
GRADIENT_MAX = 63
#: Bits of a distance-table word, centimetres.
DISTANCE_BITS = 16
#: The geometry check's per-bin counts of foot and head pixels saturate here (3 bits each), the
#: most ``StereoConfig.standing_pixels`` may ask for (docs/model.md §3.1).
SUPPORT_MAX = 7


def prom_address(left_sum, right_sum):
    """PROM address of a pair of 10-bit column sums: ``(Ls >> 3) << 7 | (Rs >> 3)``.

    Works on numpy arrays and on plain integers alike.
    """
    return ((left_sum >> 3) << 7) | (right_sum >> 3)


def _split(addresses):
    left = addresses >> 7
    right = addresses & 0x7F
    return left, right


def _signed_saturated(magnitude, left, right):
    magnitude = np.minimum(magnitude, GRADIENT_MAX)
    # Polarity (§4.1): a positive edge is an intensity rise from left to right, Rs > Ls.
    return np.where(right > left, magnitude, -magnitude).astype(np.int8)


def gradient_table(config):
    """Contents of the 16384 × 7-bit Sobel-Ratio PROM (§4.2), as signed int8 words.

    Word ``a`` holds the gradient of a pixel whose 7-bit column sums are ``l = a >> 7`` (left,
    ``(NW + 2W + SW) >> 3``) and ``r = a & 127`` (right, ``(NE + 2E + SE) >> 3``). With
    ``hi = max(l, r)``, ``lo = min(l, r)`` and ``s = config.ratio_scale``:

    * bright region, ``hi >= config.dark_level``: Sobel-Ratio,
      ``floor(s · (hi − lo) · 2 / (2·lo + 1))``, which is ``s · (hi/lo − 1)`` with each 7-bit
      sum taken at the centre of its bin (``lo + ½``), so that ``lo = 0`` needs no special case;
    * dark region, both sums below ``dark_level``: Sobel, ``floor(s · (hi − lo) / dark_level)``,
      i.e. the same difference over a fixed denominator instead of the small, noisy ``lo``;
    * the magnitude saturates at 63 and takes the sign of ``r − l``: positive where intensity
      rises from left to right, negative where it falls, 0 where the sums are equal.

    Parameters
    ----------
    config : StereoConfig
        Supplies ``ratio_scale`` and ``dark_level``.

    Returns
    -------
    numpy.ndarray
        ``int8`` array of shape ``(16384,)``, every value in −63 … 63.
    """
    left, right = _split(np.arange(PROM_DEPTH, dtype=np.int64))
    hi = np.maximum(left, right)
    lo = np.minimum(left, right)
    scale = config.ratio_scale
    ratio = (scale * (hi - lo) * 2) // (2 * lo + 1)
    sobel = (scale * (hi - lo)) // config.dark_level
    magnitude = np.where(hi >= config.dark_level, ratio, sobel)
    return _signed_saturated(magnitude, left, right)


def sobel_table(config):
    """A plain-Sobel PROM for comparison (not the paper's choice): ``|r − l| · ratio_scale / 8``.

    Same address and word format as :func:`gradient_table`; the scale makes an 8-level step
    of the 7-bit sums (a 16-level pixel step) give ``ratio_scale``. Used to show what
    Sobel-Ratio buys under changing illumination.
    """
    left, right = _split(np.arange(PROM_DEPTH, dtype=np.int64))
    magnitude = (config.ratio_scale * np.abs(right - left)) // 8
    return _signed_saturated(magnitude, left, right)


def distance_table(config):
    """Distance in centimetres for every disparity step ``0 … max_step``, rounded to the
    nearest cm.

    ``round(100 · f · B / d)`` with ``d = step / steps_per_pixel`` pixels, saturated to 16 bits;
    step 0 ("beyond range") holds 0.
    """
    step = np.arange(config.disparities, dtype=np.float64)
    scale = 100.0 * config.distance_scale_m * config.steps_per_pixel
    with np.errstate(divide="ignore"):
        cm = np.where(step > 0, np.floor(scale / np.maximum(step, 1) + 0.5), 0)
    return np.minimum(cm, (1 << DISTANCE_BITS) - 1).astype(np.int64)


def lateral_limit_table(config):
    """Lateral gate per disparity step: the largest ``|2x − (W − 1)|`` a counted pixel may have.

    A pixel at column ``x`` with disparity ``d`` lies ``X = (x − cx) · B / d`` beside the axis,
    ``cx = (W − 1) / 2``; ``|X| <= lane_half_width_m`` is ``|2x − (W − 1)| <= 2 · L · d / B``,
    ``d = step / steps_per_pixel``. Doubling keeps ``cx`` an integer; the bound is floored, so
    the table is exact integers for the model and the gateware alike. Without a gate
    (``lane_half_width_m`` None) every entry admits the whole row.
    """
    step = np.arange(config.disparities, dtype=np.float64)
    if config.lane_half_width_m is None:
        return np.full(config.disparities, 2 * config.width, dtype=np.int64)
    limit = np.floor(2.0 * config.lane_half_width_m * step
                     / (config.baseline_m * config.steps_per_pixel) + 1e-9)
    return np.minimum(limit, 2 * config.width).astype(np.int64)


def _rows_per_metre(config):
    """Rows an upright object spans per metre of its height, by disparity step: ``d / B``."""
    return np.arange(config.disparities, dtype=np.float64) / (
        config.baseline_m * config.steps_per_pixel)


def head_row_table(config):
    """The geometry check's height test by disparity step (docs/model.md §3.1): the lowest row
    in which a counted pixel of bin ``d`` stands at least ``min_object_height_m`` above the road,
    ``floor(cy + (camera_height_m − min_object_height_m) · d / B)`` clipped to ``−1 … H − 1``
    (``cy = (H − 1) / 2``; −1: not even row 0 is that high), so that a pixel in row ``y`` is a
    *head* pixel when ``y <= table[d]``. All zeros without the check."""
    if not config.geometry_check:
        return np.zeros(config.disparities, dtype=np.int64)
    per_m = _rows_per_metre(config)
    row = np.floor((config.height - 1) / 2 +
                   (config.camera_height_m - config.min_object_height_m) * per_m + 1e-9)
    return np.clip(row, -1, config.height - 1).astype(np.int64)


def road_row_table(config):
    """The geometry check's road test by disparity step (docs/model.md §3.1): the highest row
    in which a counted pixel of bin ``d`` is a *foot* pixel (``y >= table[d]``), clipped to
    ``0 … H − 1``. With the road row ``y_road = cy + camera_height_m · d / B`` in the frame,
    ``ceil(y_road − road_tolerance_m · d / B)``: within ``road_tolerance_m`` of the road. With
    the road below the frame (a near object's base out of view), the smaller of
    ``ceil(H − 1 − road_tolerance_m · d / B)`` and ``ceil(y_road − near_tolerance_m · d / B)``:
    within the tolerance of the frame's last row, or within ``near_tolerance_m`` of the road.
    All zeros without the check."""
    if not config.geometry_check:
        return np.zeros(config.disparities, dtype=np.int64)
    per_m = _rows_per_metre(config)
    road = (config.height - 1) / 2 + config.camera_height_m * per_m
    last = config.height - 1
    row = np.ceil(np.minimum(road, last) - config.road_tolerance_m * per_m - 1e-9)
    near = np.ceil(road - config.near_tolerance_m * per_m - 1e-9)
    row = np.where(road > last, np.minimum(row, near), row)
    return np.clip(row, 0, config.height - 1).astype(np.int64)
