"""Synthetic, deterministic road scenes with ground truth for the trinocular stereo pipeline.

The renderer ray-casts a small world of axis-aligned rectangles in numpy and returns the three
camera images together with the centre camera's true depth, disparity and object labels.

Geometry
--------
World coordinates are metres: ``X`` to the right, ``Y`` up, ``Z`` forward; the road is the plane
``Y = 0``. The three rectified pinhole cameras sit at ``(Xc, camera_height_m, 0)`` with
``Xc = −B`` (left), ``0`` (centre) and ``+B`` (right), ``B = config.baseline_m``, all looking
along ``+Z`` without rotation. With ``f = config.focal_px`` and the principal point
``cx = (W − 1) / 2``, ``cy = (H − 1) / 2`` (pixel centres at integer coordinates, ``u`` the
column, ``v`` the row, ``v`` growing downwards) a world point projects to::

    u = cx + f · (X − Xc) / Z        v = cy − f · (Y − camera_height_m) / Z

so a point at column ``x`` of the centre image with depth ``Z`` is at ``x − d`` in the right
image and ``x + d`` in the left one, ``d = f · B / Z`` (the convention of
:mod:`trinocular.sim.model`). The ray of image point ``(u, v)`` has the direction
``((u − cx) / f, −(v − cy) / f, 1)``, so its parameter ``t`` is the depth ``Z`` of what it hits.

Rendering
---------
Each pixel of each camera averages four rays at the sub-pixel offsets ``(±0.25, ±0.25)``, which
anti-aliases object edges. The ground truth comes from the single pixel-centre ray of the centre
camera, so a label or depth belongs to whatever that ray hits. Every texture is a function of
world coordinates (hashed value noise on an integer lattice), so the three views see the same
surface; the only per-pixel randomness is the Gaussian sensor noise added last, independently per
camera. Everything follows from ``SceneSpec.seed``.

Scene
-----
Sky (a vertical gradient) over a far treeline at ``Z = 1000`` m; a three-lane asphalt road
(``|X| < 5.25``) with dashed lane lines at ``X = ±1.75`` and solid edge lines covering
``5.25 ≤ |X| ≤ 5.40``, grass beyond; an optional lead vehicle in the ego lane and a second one in
the right-hand lane (``X = +3.5``), each a box with rear window, tail lights, licence plate,
bumper, tyres and a shadow on the road; optional delineator posts at ``X = −6`` and a guard rail
with posts at ``X = +6.5``. A 256 × 256 triplet renders in a few hundred milliseconds.

Clutter
-------
``SceneSpec.clutter`` adds what real roads have and the clean scene lacks, drawn from a random
stream of its own (``clutter="none"``, the default, renders exactly the scenes it always did):
``"light"`` adds regularly spaced fence posts and lamp posts on both sides, converging at the
vanishing point, buildings and trees towards the horizon, a vehicle in a next lane and shadows
across the road; ``"heavy"`` adds more and nearer of each, an overhead gantry, vehicles in both
next lanes, and, half the time, a second vehicle in the ego lane behind the lead one.
``SceneSpec.lead_kind`` makes the lead vehicle a car, a van or a truck. Every object is listed
in ``Scene.truth["objects"]``.
"""

import json
import math
import numbers
from dataclasses import asdict, dataclass
from pathlib import Path

import cv2
import numpy as np

from ..hdl.config import StereoConfig

__all__ = [
    "SceneSpec", "Scene", "LABELS", "CAMERA_SIDES", "CLUTTER", "VEHICLE_KINDS", "LANE_WIDTH",
    "render_scene", "write_scene", "project",
]

#: Label values of :attr:`Scene.labels`.
LABELS = {"sky": 0, "road": 1, "marking": 2, "lead": 3, "second": 4, "roadside": 5,
          "other_vehicle": 6, "structure": 7}
#: ``SceneSpec.clutter`` values, from none to the most.
CLUTTER = ("none", "light", "heavy")
#: Camera ``X`` position in units of the baseline: left at ``−B``, right at ``+B``.
CAMERA_SIDES = {"left": -1, "center": 0, "right": 1}

# --- world layout, metres --------------------------------------------------------------------

#: Width of a lane, metres: the ego lane is centred on X = 0, the next ones on ±LANE_WIDTH.
LANE_WIDTH = 3.5
_ROAD_HALF = 5.25                   # asphalt up to here, then the solid edge line
_VERGE = 5.40                       # outer side of the edge line; grass beyond
_LINE_WIDTH = 0.15
_DASH_X = 1.75
_DASH_LENGTH, _DASH_PERIOD = 3.0, 12.0

_CAR_HALF_WIDTH, _CAR_LENGTH = 0.9, 4.5
_CAR_BOTTOM, _CAR_TOP = 0.25, 1.45
#: Vehicle kinds: half width, height of the top and length, metres.
VEHICLE_KINDS = {"car": (_CAR_HALF_WIDTH, _CAR_TOP, _CAR_LENGTH), "van": (1.0, 2.3, 5.2),
                 "truck": (1.25, 3.5, 10.0)}
_TYRE_TOP, _TYRE_X = 0.27, (0.58, 0.86)
_REAR_TYRE_DZ, _FRONT_TYRE_DZ = 0.5, 3.7
_SHADOW_HALF_WIDTH, _SHADOW_LEAD = 0.95, 0.1
_BODY_SHADES = (45.0, 150.0, 175.0, 200.0, 60.0)   # all far enough from the asphalt's 100

_POLE_X, _POLE_HALF, _POLE_TOP = -6.0, 0.06, 1.0
_POLE_FIRST, _POLE_LAST, _POLE_PERIOD = 8.0, 200.0, 25.0
_RAIL_X, _RAIL_Y = 6.5, (0.55, 0.85)
_RAIL_FIRST, _RAIL_LAST = 6.0, 300.0
_RAIL_POST_HALF, _RAIL_POST_PERIOD = 0.075, 4.0

_TREELINE_Z = 1000.0
_TREELINE_Y = (6.0, 25.0)           # lowest and highest top: ~3 to ~15 px at f = 640

_SKY_HORIZON, _SKY_TOP = 175.0, 205.0

_MIN_DISTANCE, _MAX_DISTANCE = 2.0, 500.0
_MAX_ILLUMINATION = 4.0
_CAMERA_HEIGHT = (0.3, 5.0)         # above the car's underside, below the lowest treeline top

# Hash salts, one per texture, so that the textures of one seed are independent of each other.
_SALT_ROAD, _SALT_ROAD_COARSE, _SALT_GRASS, _SALT_GRASS_COARSE = 1, 2, 3, 4
_SALT_MARK, _SALT_TREES, _SALT_SKYLINE, _SALT_RAIL = 5, 6, 7, 8
_SALT_BUILDING = 9
_CLUTTER_STREAM = 0xC1A77E5         # the clutter's random stream: SeedSequence((seed, this))

_T_MIN = 1e-6                       # hits closer than this are the ray's own origin


# --- the specification of a scene ------------------------------------------------------------

def _is_real(value):
    return isinstance(value, numbers.Real) and not isinstance(value, bool)


def _check_distance(name, value):
    if value is None:
        return
    if not _is_real(value) or not value > 0 or math.isinf(value):
        raise TypeError(f"{name} must be a positive number or None, not {value!r}")
    if not _MIN_DISTANCE <= value <= _MAX_DISTANCE:
        raise ValueError(f"{name} must be between {_MIN_DISTANCE:g} and {_MAX_DISTANCE:g} m "
                         f"(got {value!r})")


@dataclass(frozen=True)
class SceneSpec:
    """What to put in a synthetic road scene.

    Parameters
    ----------
    lead_distance_m : float or None
        Distance ``D`` of the lead vehicle's rear face (the plane ``Z = D``) in the ego lane,
        from 2 to 500 m; ``None`` for no lead vehicle.
    seed : int
        Seed of everything random: textures, dash and pole phases, body shades, sensor noise.
    illumination : float
        Factor on all radiance (1 day, 0.5 or 0.25 dusk), above 0 and at most 4.
    second_vehicle_m : float or None
        Rear-face distance of a vehicle in the right-hand lane (centred on ``X = +3.5`` m), from
        2 to 500 m; ``None`` for none.
    poles : bool
        Delineator posts every 25 m at ``X = −6`` m.
    guard_rail : bool
        Guard rail with posts every 4 m at ``X = +6.5`` m.
    noise_sigma : float
        Standard deviation of the Gaussian sensor noise in gray levels, at least 0.
    lead_offset_m : float
        Lateral position of the lead vehicle's centre, ``|offset| ≤ 4.35`` m so that it stays on
        the asphalt.
    camera_height_m : float
        Height of the three cameras above the road, from 0.3 to 5 m.
    noise_frame : int
        Which frame of a sequence the sensor noise belongs to: the frames of one sequence share
        the seed (textures, shades, phases) but need noise of their own. 0 is the noise of a
        single scene.
    clutter : {"none", "light", "heavy"}
        Roadside structure, buildings, next-lane vehicles and shadows beyond the clean scene
        (see the module's *Clutter*); drawn from the seed, the same for every frame of a
        sequence.
    lead_kind : {"car", "van", "truck"}
        Size of the lead vehicle (:data:`VEHICLE_KINDS`).

    Raises
    ------
    TypeError
        A field of the wrong type, or a number that must be positive and is not.
    ValueError
        A number out of its range, or a lead vehicle that would overlap the second one.
    """

    lead_distance_m: float | None = 20.0
    seed: int = 0
    illumination: float = 1.0
    second_vehicle_m: float | None = None
    poles: bool = True
    guard_rail: bool = True
    noise_sigma: float = 2.0
    lead_offset_m: float = 0.0
    camera_height_m: float = 1.2
    noise_frame: int = 0
    clutter: str = "none"
    lead_kind: str = "car"

    def __post_init__(self):
        if self.clutter not in CLUTTER:
            raise ValueError(f"clutter must be one of {', '.join(CLUTTER)}, not "
                             f"{self.clutter!r}")
        if self.lead_kind not in VEHICLE_KINDS:
            raise ValueError(f"lead_kind must be one of {', '.join(VEHICLE_KINDS)}, not "
                             f"{self.lead_kind!r}")
        _check_distance("lead_distance_m", self.lead_distance_m)
        _check_distance("second_vehicle_m", self.second_vehicle_m)
        if (isinstance(self.seed, bool) or not isinstance(self.seed, numbers.Integral) or
                self.seed < 0):
            raise TypeError(f"seed must be a non-negative integer, not {self.seed!r}")
        if (isinstance(self.noise_frame, bool) or
                not isinstance(self.noise_frame, numbers.Integral) or self.noise_frame < 0):
            raise TypeError(f"noise_frame must be a non-negative integer, not "
                            f"{self.noise_frame!r}")
        if not _is_real(self.illumination) or not self.illumination > 0:
            raise TypeError(f"illumination must be a positive number, not {self.illumination!r}")
        if not self.illumination <= _MAX_ILLUMINATION:
            raise ValueError(f"illumination must be at most {_MAX_ILLUMINATION:g} "
                             f"(got {self.illumination!r})")
        for name in ("poles", "guard_rail"):
            if not isinstance(getattr(self, name), bool):
                raise TypeError(f"{name} must be a bool, not {getattr(self, name)!r}")
        if (not _is_real(self.noise_sigma) or not self.noise_sigma >= 0 or
                math.isinf(self.noise_sigma)):
            raise TypeError(f"noise_sigma must be a non-negative number, not "
                            f"{self.noise_sigma!r}")
        if not _is_real(self.lead_offset_m) or not math.isfinite(self.lead_offset_m):
            raise TypeError(f"lead_offset_m must be a finite number, not {self.lead_offset_m!r}")
        limit = _ROAD_HALF - VEHICLE_KINDS[self.lead_kind][0]
        if abs(self.lead_offset_m) > limit:
            raise ValueError(f"lead_offset_m must be between {-limit:g} and {limit:g} m "
                             f"(got {self.lead_offset_m!r})")
        if (not _is_real(self.camera_height_m) or not self.camera_height_m > 0 or
                math.isinf(self.camera_height_m)):
            raise TypeError(f"camera_height_m must be a positive number, not "
                            f"{self.camera_height_m!r}")
        lo, hi = _CAMERA_HEIGHT
        if not lo <= self.camera_height_m <= hi:
            raise ValueError(f"camera_height_m must be between {lo:g} and {hi:g} m "
                             f"(got {self.camera_height_m!r})")
        if self.lead_distance_m is not None and self.second_vehicle_m is not None:
            half, _, length = VEHICLE_KINDS[self.lead_kind]
            apart_x = abs(self.lead_offset_m - LANE_WIDTH) >= half + _CAR_HALF_WIDTH
            apart_z = (self.second_vehicle_m - self.lead_distance_m >= length or
                       self.lead_distance_m - self.second_vehicle_m >= _CAR_LENGTH)
            if not (apart_x or apart_z):
                raise ValueError(
                    f"the lead vehicle (offset {self.lead_offset_m!r} m, at "
                    f"{self.lead_distance_m!r} m) would overlap the second vehicle "
                    f"(offset {LANE_WIDTH:g} m, at {self.second_vehicle_m!r} m)")

    def to_dict(self):
        """Plain JSON-able dictionary of every field."""
        return {k: (v.item() if isinstance(v, np.generic) else v)
                for k, v in asdict(self).items()}


@dataclass(eq=False)
class Scene:
    """A rendered triplet with the centre camera's ground truth.

    Attributes
    ----------
    left, center, right : numpy.ndarray
        ``uint8`` images ``(H, W)``, ``I[y, x]``, row 0 at the top.
    depth : numpy.ndarray
        ``float32`` ``(H, W)``: ``Z`` of what the centre camera's pixel-centre ray hits,
        ``np.inf`` for the sky (the treeline is at 1000 m).
    disparity : numpy.ndarray
        ``float32`` ``(H, W)``: ``f · B / depth``, 0 for the sky.
    labels : numpy.ndarray
        ``uint8`` ``(H, W)``, values of :data:`LABELS`: 0 sky and treeline, 1 road and verge,
        2 lane marking, 3 lead vehicle (any part, tyres included), 4 second vehicle, 5 pole or
        guard rail (and the clutter's posts), 6 a vehicle of the clutter, 7 a building, tree
        or gantry of the clutter.
    truth : dict
        JSON-able: ``lead_distance_m``, ``lead_disparity``, ``second_vehicle_m``,
        ``second_disparity`` (``None`` without the vehicle), ``lead_bbox`` (half-open
        ``[x0, y0, x1, y1]`` box of the centre-image pixels labelled lead, ``None`` when none
        is), ``lead_visible`` (the share of the lead vehicle's pixels the centre camera sees,
        below 1 when something nearer hides part of it; ``None`` without it),
        ``objects`` (every object: ``kind``, ``label``, the ``x`` of its centre, its nearest
        ``z``, ``width``, ``height`` and ``length``, metres, ``disparity`` at ``z`` and
        ``far_disparity`` at ``z + length``), ``spec`` and
        ``config`` (the two as dictionaries).
    """

    left: np.ndarray
    center: np.ndarray
    right: np.ndarray
    depth: np.ndarray
    disparity: np.ndarray
    labels: np.ndarray
    truth: dict


def project(config, x, y, z, camera="center", camera_height_m=1.2):
    """Image coordinates of world points in one of the three cameras.

    Parameters
    ----------
    config : StereoConfig
        Frame size, focal length and baseline.
    x, y, z : float or array_like
        World coordinates in metres; ``z`` must be positive.
    camera : {"left", "center", "right"}
        The camera, at ``X = −B``, ``0`` or ``+B``.
    camera_height_m : float
        Height of the cameras above the road.

    Returns
    -------
    u, v : float or numpy.ndarray
        Column and row, pixel centres at integers:
        ``u = cx + f · (x − Xc) / z``, ``v = cy − f · (y − camera_height_m) / z``.
    """
    if camera not in CAMERA_SIDES:
        raise ValueError(f"camera must be one of {', '.join(CAMERA_SIDES)}, not {camera!r}")
    xc = CAMERA_SIDES[camera] * config.baseline_m
    cx, cy = (config.width - 1) / 2, (config.height - 1) / 2
    x, y, z = (np.asarray(a, dtype=np.float64) for a in (x, y, z))
    u = cx + config.focal_px * (x - xc) / z
    v = cy - config.focal_px * (y - camera_height_m) / z
    return (u.item(), v.item()) if u.ndim == 0 else (u, v)


# --- seeded textures -------------------------------------------------------------------------

_MASK64 = (1 << 64) - 1
_K1, _K2 = np.uint64(0x9E3779B97F4A7C15), np.uint64(0xC2B2AE3D27D4EB4F)
_K3, _K4 = np.uint64(0xFF51AFD7ED558CCD), np.uint64(0xC4CEB9FE1A85EC53)


def _key(seed_key, salt):
    return np.uint64((seed_key * 0x100000001B3 + salt * 0x9E3779B97F4A7C15) & _MASK64)


def _hash(i, j, key):
    """Uniform ``[0, 1)`` value of each integer lattice point ``(i, j)`` (a murmur3 finaliser)."""
    # Wrapping uint64 arithmetic is the point here; numpy arrays wrap silently.
    z = (i.astype(np.int64).view(np.uint64) * _K1) ^ (j.astype(np.int64).view(np.uint64) * _K2)
    z ^= key
    z ^= z >> np.uint64(33)
    z *= _K3
    z ^= z >> np.uint64(33)
    z *= _K4
    z ^= z >> np.uint64(33)
    return (z >> np.uint64(11)).astype(np.float64) * (1.0 / (1 << 53))


def _value_noise(x, y, key):
    """Bilinearly interpolated lattice noise in ``[−1, 1)`` at ``(x, y)`` in lattice units."""
    fx, fy = np.floor(x), np.floor(y)
    i, j = fx.astype(np.int64), fy.astype(np.int64)
    ax, ay = x - fx, y - fy
    top = _hash(i, j, key) * (1 - ax) + _hash(i + 1, j, key) * ax
    bottom = _hash(i, j + 1, key) * (1 - ax) + _hash(i + 1, j + 1, key) * ax
    return 2 * (top * (1 - ay) + bottom * ay) - 1


def _smooth_noise_1d(x, key):
    """Smooth (smoothstep-interpolated) lattice noise in ``[0, 1)`` of one coordinate."""
    fx = np.floor(x)
    i = fx.astype(np.int64)
    a = x - fx
    a = a * a * (3 - 2 * a)
    zero = np.zeros_like(i)
    return _hash(i, zero, key) * (1 - a) + _hash(i + 1, zero, key) * a


def _texture(x, y, scale, amplitude, key, footprint):
    """Value-noise texture of ``scale`` metres, faded out where a pixel covers many texels.

    The fade is a cheap prefilter: where a pixel's footprint is much larger than the texture
    scale, the four sub-samples could not average the texture properly and would alias it into
    per-pixel noise that differs between the views. It depends on world coordinates only, so it
    keeps the views consistent.
    """
    weight = 1.0 / (1.0 + (footprint / scale) ** 2)
    out = np.zeros_like(x)
    near = weight > 0.01
    if near.any():
        out[near] = amplitude * weight[near] * _value_noise(x[near] / scale, y[near] / scale, key)
    return out


# --- scene objects ---------------------------------------------------------------------------

def _hit_point(origin, direction, t):
    return tuple(o + t * d for o, d in zip(origin, direction, strict=True))


class _Rect:
    """Rectangle in the plane ``P[axis] = value``, bounded on the two other axes.

    ``bounds`` maps each other axis (0 X, 1 Y, 2 Z) to ``(lo, hi)``; ``shade(X, Y, Z)`` gives the
    radiance of hit points and ``label`` their label. ``outward`` (±1) is the side of the plane
    the face is seen from, when it is one face of a closed box.
    """

    def __init__(self, axis, value, bounds, shade, label, outward=0):
        self.axis, self.value, self.bounds = axis, value, bounds
        self.shade_fn, self.label, self.outward = shade, label, outward

    def intersect(self, origin, direction):
        if self.outward * (origin[self.axis] - self.value) < 0:
            # Back-face culling: the box's other faces hide this one, so skip the work.
            return np.zeros(0, np.intp), np.zeros(0)
        (a1, (lo1, hi1)), (a2, (lo2, hi2)) = self.bounds.items()
        with np.errstate(divide="ignore", invalid="ignore"):
            t = (self.value - origin[self.axis]) / direction[self.axis]
            p = origin[a1] + t * direction[a1]
            # The first bound already rejects most rays; test the second on the survivors only.
            idx = np.flatnonzero((p >= lo1) & (p <= hi1) & (t > _T_MIN))
            t = t[idx]
            p = origin[a2] + t * direction[a2][idx]
        keep = (p >= lo2) & (p <= hi2)
        return idx[keep], t[keep]

    def shade(self, x, y, z):
        return self.shade_fn(x, y, z)

    def labels(self, x, y, z):
        return np.full(x.shape, self.label, np.uint8)


def _flat(value):
    return lambda x, y, z: np.full(x.shape, float(value))


def _slab(o, d, lo, hi):
    """Ray parameters ``[t0, t1]`` for which ``o + t · d`` lies in ``[lo, hi]``."""
    with np.errstate(divide="ignore", invalid="ignore"):
        ta, tb = (lo - o) / d, (hi - o) / d
    t0, t1 = np.minimum(ta, tb), np.maximum(ta, tb)
    inside = (o >= lo) & (o <= hi)          # a ray parallel to the slab: all t or none
    parallel = d == 0
    t0 = np.where(parallel, np.where(inside, -np.inf, np.inf), t0)
    t1 = np.where(parallel, np.where(inside, np.inf, -np.inf), t1)
    return t0, t1


class _PostRow:
    """Front-facing rectangles (planes ``Z = first + k · period``) sharing X and Y bounds.

    Intersected in closed form rather than post by post: the nearest post a ray hits is the
    first plane ``Z = first + k · period`` inside the span of ``t`` where the ray is within the
    X and Y bounds (``t`` equals ``Z`` because the ray's Z component is 1).
    """

    def __init__(self, x_bounds, y_bounds, first, last, period, shade, label):
        self.x_bounds, self.y_bounds = x_bounds, y_bounds
        self.first, self.last, self.period = first, last, period
        self.shade_fn, self.label = shade, label

    def intersect(self, origin, direction):
        tx0, tx1 = _slab(origin[0], direction[0], *self.x_bounds)
        lo = np.maximum(tx0, max(self.first, _T_MIN))
        hi = np.minimum(tx1, self.last)
        idx = np.flatnonzero(lo <= hi)
        ty0, ty1 = _slab(origin[1], direction[1][idx], *self.y_bounds)
        lo, hi = np.maximum(lo[idx], ty0), np.minimum(hi[idx], ty1)
        z = self.first + np.ceil((lo - self.first) / self.period) * self.period
        keep = (lo <= hi) & (z <= hi)
        return idx[keep], z[keep]

    def shade(self, x, y, z):
        return self.shade_fn(x, y, z)

    def labels(self, x, y, z):
        return np.full(x.shape, self.label, np.uint8)


class _Ground:
    """The road plane ``Y = 0``: asphalt, lane markings, verge, and the vehicles' shadows."""

    def __init__(self, config, camera_height, seed_key, dash_phase, shadows):
        self.f, self.h = config.focal_px, camera_height
        self.seed_key, self.dash_phase, self.shadows = seed_key, dash_phase, shadows

    def intersect(self, origin, direction):
        idx = np.flatnonzero(direction[1] < 0)
        return idx, -origin[1] / direction[1][idx]

    def _marking(self, x, z):
        ax = np.abs(x)
        dashed = ((np.abs(ax - _DASH_X) <= _LINE_WIDTH / 2) &
                  (np.mod(z - self.dash_phase, _DASH_PERIOD) < _DASH_LENGTH))
        return dashed | ((ax >= _ROAD_HALF) & (ax <= _VERGE))

    def shade(self, x, y, z):
        # Ground footprint of one pixel row; the same in all three views at a given Z.
        footprint = z * z / (self.f * self.h)
        key = self.seed_key
        marking = self._marking(x, z)
        grass = (np.abs(x) > _VERGE) & ~marking
        asphalt = ~grass & ~marking
        out = np.empty_like(x)
        for mask, base, octaves in (
                (asphalt, 100.0, ((0.3, 8.0, _SALT_ROAD), (1.5, 3.0, _SALT_ROAD_COARSE))),
                (grass, 70.0, ((0.3, 10.0, _SALT_GRASS), (2.0, 6.0, _SALT_GRASS_COARSE))),
                (marking, 200.0, ((0.3, 4.0, _SALT_MARK),))):
            xm, zm, fm = x[mask], z[mask], footprint[mask]
            value = np.full(xm.shape, base)
            for scale, amplitude, salt in octaves:
                value += _texture(xm, zm, scale, amplitude, _key(key, salt), fm)
            out[mask] = value
        for x0, x1, z0, z1 in self.shadows:
            out = np.where((x >= x0) & (x <= x1) & (z >= z0) & (z <= z1), out * 0.35, out)
        return out

    def labels(self, x, y, z):
        return np.where(self._marking(x, z), LABELS["marking"], LABELS["road"]).astype(np.uint8)


class _Treeline:
    """Far hills and trees: the plane ``Z = 1000`` m below a seeded, smooth skyline."""

    def __init__(self, config, seed_key):
        self.footprint = _TREELINE_Z / config.focal_px
        self.key_top = _key(seed_key, _SALT_SKYLINE)
        self.key_trees = _key(seed_key, _SALT_TREES)

    def top(self, x):
        """Height of the skyline above the road at ``X = x``."""
        p = (0.5 * _smooth_noise_1d(x / 60.0, self.key_top) +
             0.3 * _smooth_noise_1d(x / 20.0 + 1000.0, self.key_top) +
             0.2 * _smooth_noise_1d(x / 7.0 + 2000.0, self.key_top))
        lo, hi = _TREELINE_Y
        return lo + (hi - lo) * p

    def intersect(self, origin, direction):
        y = origin[1] + _TREELINE_Z * direction[1]
        idx = np.flatnonzero((y >= 0) & (y <= _TREELINE_Y[1]))
        x = origin[0] + _TREELINE_Z * direction[0][idx]
        idx = idx[y[idx] <= self.top(x)]
        return idx, np.full(idx.shape, _TREELINE_Z)

    def shade(self, x, y, z):
        return 90.0 + _texture(x, y, 4.0, 8.0, self.key_trees, np.full(x.shape, self.footprint))

    def labels(self, x, y, z):
        return np.full(x.shape, LABELS["sky"], np.uint8)


def _rear_face(xc, body, kind="car"):
    """Radiance of a vehicle's rear face: body, window, tail lights, plate and bumper."""
    if kind != "car":
        return _box_rear(xc, body, kind)

    def shade(x, y, z):
        lx, ax = x - xc, np.abs(x - xc)
        out = np.full(x.shape, body)
        out = np.where(y <= 0.40, 50.0, out)                                        # bumper
        out = np.where((np.abs(lx) <= 0.26) & (y >= 0.45) & (y <= 0.57), 215.0, out)  # plate
        light = (ax >= 0.60) & (ax <= 0.86) & (y >= 0.78) & (y <= 0.98)
        core = (ax >= 0.66) & (ax <= 0.80) & (y >= 0.83) & (y <= 0.93)
        out = np.where(light, 90.0, out)
        out = np.where(core, 130.0, out)
        out = np.where((np.abs(lx) <= 0.72) & (y >= 1.0) & (y <= 1.38), 35.0, out)  # window
        return out
    return shade


def _box_rear(xc, body, kind):
    """A van's or a truck's rear face: doors with a seam, lights low at the sides, a plate,
    a bumper; a van has a window pair, a truck a rib every 0.6 m."""
    half, top, _ = VEHICLE_KINDS[kind]

    def shade(x, y, z):
        lx, ax = x - xc, np.abs(x - xc)
        out = np.full(x.shape, body)
        out = np.where(y <= 0.45, 50.0, out)                                         # bumper
        out = np.where((np.abs(lx) <= 0.26) & (y >= 0.50) & (y <= 0.62), 215.0, out)  # plate
        light = (ax >= half - 0.30) & (ax <= half - 0.05) & (y >= 0.70) & (y <= 0.95)
        out = np.where(light, 110.0, out)
        out = np.where((ax <= 0.02) & (y >= 0.5), 0.6 * body, out)                    # seam
        if kind == "van":
            window = (ax >= 0.10) & (ax <= half - 0.20) & (y >= top - 0.9) & (y <= top - 0.3)
            out = np.where(window, 35.0, out)
        else:
            rib = np.mod(y - 0.5, 0.6) < 0.05
            out = np.where(rib & (y >= 0.5), 0.85 * body, out)
        return out
    return shade


def _vehicle(xc, distance, body, label, kind="car"):
    """Rectangles of one vehicle whose rear face is the plane ``Z = distance``."""
    half, top, length = VEHICLE_KINDS[kind]
    x0, x1 = xc - half, xc + half
    z1 = distance + length
    y_body = (_CAR_BOTTOM, top)
    parts = [
        _Rect(2, distance, {0: (x0, x1), 1: y_body}, _rear_face(xc, body, kind), label, -1),
        _Rect(0, x0, {1: y_body, 2: (distance, z1)}, _flat(0.8 * body), label, -1),
        _Rect(0, x1, {1: y_body, 2: (distance, z1)}, _flat(0.8 * body), label, +1),
        # The roof only shows from cameras mounted above it.
        _Rect(1, top, {0: (x0, x1), 2: (distance, z1)}, _flat(min(255.0, 1.1 * body)),
              label, +1),
    ]
    widen = half - _CAR_HALF_WIDTH          # tyres sit at the body's sides
    for dz in (_REAR_TYRE_DZ, length - (_CAR_LENGTH - _FRONT_TYRE_DZ)):
        for sign in (-1, 1):
            tx = sorted(xc + sign * (a + widen) for a in _TYRE_X)
            parts.append(_Rect(2, distance + dz, {0: tuple(tx), 1: (0.0, _TYRE_TOP)},
                               _flat(25.0), label, -1))
    shadow = (xc - half - 0.05, xc + half + 0.05, distance - _SHADOW_LEAD, z1)
    return parts, shadow


def _pole_shade(x, y, z):
    return np.where((y >= 0.75) & (y <= 0.85), 40.0, 220.0)


def _rail_shade(key, focal_px):
    def shade(x, y, z):
        groove = (y >= 0.68) & (y <= 0.72)
        # Seen at a grazing angle, one pixel spans this much rail (cameras near X = 0).
        footprint = z * z / (focal_px * _RAIL_X)
        out = 165.0 + _texture(z, y, 1.0, 5.0, key, footprint)
        return np.where(groove, out - 30.0, out)
    return shade


def _object(kind, label, x, z, width, height, config, length=0.0):
    """A ``truth["objects"]`` entry; ``far_disparity`` is that of its far end, ``length``
    beyond ``z`` (a vehicle's side)."""
    return {"kind": kind, "label": label, "x": round(float(x), 3), "z": round(float(z), 3),
            "width": round(float(width), 3), "height": round(float(height), 3),
            "length": round(float(length), 3),
            "disparity": round(config.distance_scale_m / float(z), 4),
            "far_disparity": round(config.distance_scale_m / (float(z) + length), 4)}


def _building_shade(key, base, window_w, window_h, along):
    """A facade: seeded texture with a regular grid of dark windows (repeated structure).
    ``along`` is the axis the facade runs along (0 X for a front face, 2 Z for a side)."""
    def shade(x, y, z):
        u = x if along == 0 else z
        out = base + _texture(u, y, 2.0, 6.0, key, np.full(x.shape, 0.05))
        window = (np.mod(u, window_w) < 0.55 * window_w) & (np.mod(y, window_h) > 0.45 * window_h)
        return np.where(window & (y > 1.0), 0.45 * out, out)
    return shade


def _tree_shade(key):
    def shade(x, y, z):
        return 75.0 + _texture(x + z, y, 0.7, 18.0, key, np.full(x.shape, 0.05))
    return shade


def _block(x0, x1, z0, z1, top, front_shade, side_shade, label):
    """A box standing on the road plane beside it: its front face and the side facing the road
    (the others are hidden from cameras near ``X = 0``)."""
    side_x, outward = (x0, -1) if x0 > 0 else (x1, +1)
    return [_Rect(2, z0, {0: (x0, x1), 1: (0.0, top)}, front_shade, label, -1),
            _Rect(0, side_x, {1: (0.0, top), 2: (z0, z1)}, side_shade, label, outward)]


def _clear_of(placed, x, z, half, length):
    """Whether a vehicle at ``(x, z)`` of that half width and length overlaps none of
    ``placed``, ``(x, z, half width, length)`` each: apart sideways, or one wholly behind."""
    return all(abs(x - px) >= half + ph or z - pz >= pl or pz - z >= length
               for px, pz, ph, pl in placed)


def _clutter(config, spec, seed_key, lead):
    """Objects, shadows and truth entries of ``spec.clutter`` (module docstring, *Clutter*).

    Drawn from a random stream of their own, so that the clean scene of a seed is the same
    with and without clutter. ``lead`` is ``(x, z, half width, length)`` of the lead vehicle,
    or None.
    """
    objects, shadows, truth = [], [], []
    if spec.clutter == "none":
        return objects, shadows, truth
    heavy = spec.clutter == "heavy"
    rng = np.random.default_rng(np.random.SeedSequence((spec.seed, _CLUTTER_STREAM)))
    roadside = LABELS["roadside"]
    structure = LABELS["structure"]

    # Regularly spaced posts on both sides: fence posts every 2.5 m (1 m in heavy clutter,
    # a second fence further out), lamp posts every 30 m; they converge at the vanishing point.
    fences = [(-7.5, 2.5), (7.8, 2.5)] + ([(-9.0, 1.0), (9.5, 1.5)] if heavy else [])
    for x, period in fences:
        first = float(rng.uniform(3.0, 3.0 + period))
        objects.append(_PostRow((x - 0.05, x + 0.05), (0.0, 1.1), first, 200.0, period,
                                _flat(float(rng.uniform(30.0, 60.0))), roadside))
        truth.append(_object("fence posts", roadside, x, first, 0.1, 1.1, config))
    for x in (-8.5, 8.5):
        first = float(rng.uniform(10.0, 40.0))
        objects.append(_PostRow((x - 0.1, x + 0.1), (0.0, 8.0), first, 300.0, 30.0,
                                _flat(float(rng.uniform(120.0, 200.0))), roadside))
        truth.append(_object("lamp posts", roadside, x, first, 0.2, 8.0, config))

    # Buildings and trees towards the horizon (nearer ones in heavy clutter).
    count, z_near = (12, 25.0) if heavy else (6, 60.0)
    for k in range(count):
        side = 1 if k % 2 else -1
        inner = float(rng.uniform(11.0, 30.0))
        width, depth = float(rng.uniform(4.0, 20.0)), float(rng.uniform(5.0, 20.0))
        z0 = float(rng.uniform(z_near, 400.0))
        x0, x1 = (inner, inner + width) if side > 0 else (-inner - width, -inner)
        key = _key(seed_key, _SALT_BUILDING + 1 + k)
        if rng.random() < 0.5:
            top = float(rng.uniform(4.0, 18.0))
            base = float(rng.uniform(90.0, 190.0))
            win_w, win_h = float(rng.uniform(1.5, 3.0)), float(rng.uniform(2.5, 3.5))
            objects += _block(x0, x1, z0, z0 + depth, top,
                              _building_shade(key, base, win_w, win_h, 0),
                              _building_shade(key, 0.85 * base, win_w, win_h, 2), structure)
            truth.append(_object("building", structure, (x0 + x1) / 2, z0, width, top, config))
        else:
            top = float(rng.uniform(4.0, 10.0))
            objects += _block(x0, x1, z0, z0 + depth, top, _tree_shade(key), _tree_shade(key),
                              structure)
            truth.append(_object("trees", structure, (x0 + x1) / 2, z0, width, top, config))

    # An overhead gantry with two signs.
    if heavy:
        zg = float(rng.uniform(25.0, 120.0))
        beam = (5.4, 6.2)
        sign_x = float(rng.uniform(-4.0, 1.0))

        def gantry_shade(x, y, z, sign_x=sign_x):
            sign = ((np.abs(x - sign_x) <= 1.5) | (np.abs(x - sign_x - 4.0) <= 1.2)) & (y >= 5.5)
            return np.where(sign, 60.0, 150.0)
        objects.append(_Rect(2, zg, {0: (-8.6, 8.6), 1: beam}, gantry_shade, structure, -1))
        for x in (-8.6, 8.2):
            objects.append(_Rect(2, zg, {0: (x, x + 0.4), 1: (0.0, beam[0])}, _flat(140.0),
                                 structure, -1))
        truth.append(_object("gantry", structure, 0.0, zg, 17.2, beam[1], config))

    # Vehicles in the next lanes, kept clear of the lead vehicle and of each other; in heavy
    # clutter one of them is changing lanes, over the lane line, where it can hide part of the
    # lead vehicle.
    placed = [] if lead is None else [lead]
    if spec.second_vehicle_m is not None:
        placed.append((LANE_WIDTH, spec.second_vehicle_m, _CAR_HALF_WIDTH, _CAR_LENGTH))
    side = (-1, 1)[int(rng.integers(2))]
    lanes = ([-LANE_WIDTH, LANE_WIDTH, side * _DASH_X] if heavy else [side * LANE_WIDTH])
    for lane in lanes:
        kind = str(rng.choice(list(VEHICLE_KINDS)))
        half, top, length = VEHICLE_KINDS[kind]
        x = lane + float(rng.uniform(-0.5, 0.5))
        z = float(rng.uniform(6.0, 90.0))
        shade = float(rng.choice(_BODY_SHADES))
        if not _clear_of(placed, x, z, half, length):
            continue
        placed.append((x, z, half, length))
        parts, shadow = _vehicle(x, z, shade, LABELS["other_vehicle"], kind)
        objects += parts
        shadows.append(shadow)
        truth.append(_object(kind, LABELS["other_vehicle"], x, z, 2 * half, top, config,
                             length))

    # A second vehicle in the ego lane behind the lead one, half the time in heavy clutter.
    if heavy and lead is not None and rng.random() < 0.5:
        kind = str(rng.choice(["van", "truck"]))
        half, top, length = VEHICLE_KINDS[kind]
        x = lead[0] + float(rng.uniform(-0.8, 0.8))
        z = lead[1] + lead[3] + float(rng.uniform(8.0, 30.0))
        if z <= _MAX_DISTANCE and _clear_of(placed, x, z, half, length):
            parts, shadow = _vehicle(x, z, float(rng.choice(_BODY_SHADES)),
                                     LABELS["other_vehicle"], kind)
            objects += parts
            shadows.append(shadow)
            truth.append(_object(f"{kind} behind the lead", LABELS["other_vehicle"], x, z,
                                 2 * half, top, config, length))

    # Shadows of trees and bridges across the road.
    for _ in range(int(rng.integers(3, 6)) if heavy else int(rng.integers(1, 3))):
        z0 = float(rng.uniform(6.0, 80.0))
        shadows.append((-_VERGE, _VERGE, z0, z0 + float(rng.uniform(1.0, 6.0))))
    return objects, shadows, truth


def _build(config, spec):
    """The objects of the scene, the sensor-noise generators and the derived random choices."""
    root = np.random.SeedSequence(spec.seed)
    scene_seq, *noise_seqs = root.spawn(4)
    if spec.noise_frame:    # frame 0 keeps the noise single scenes always had
        noise_seqs = np.random.SeedSequence((spec.seed, spec.noise_frame)).spawn(3)
    rng = np.random.default_rng(scene_seq)
    seed_key = int(rng.integers(0, 1 << 63))
    dash_phase = float(rng.uniform(0, _DASH_PERIOD))
    pole_phase = float(rng.uniform(0, _POLE_PERIOD))
    shades = [float(s) for s in rng.permutation(_BODY_SHADES)]

    objects, shadows, truth = [], [], []
    lead = None
    if spec.lead_distance_m is not None:
        parts, shadow = _vehicle(spec.lead_offset_m, spec.lead_distance_m, shades[0],
                                 LABELS["lead"], spec.lead_kind)
        objects += parts
        shadows.append(shadow)
        half, top, length = VEHICLE_KINDS[spec.lead_kind]
        lead = (spec.lead_offset_m, spec.lead_distance_m, half, length)
        truth.append(_object(f"lead {spec.lead_kind}", LABELS["lead"], spec.lead_offset_m,
                             spec.lead_distance_m, 2 * half, top, config, length))
    if spec.second_vehicle_m is not None:
        parts, shadow = _vehicle(LANE_WIDTH, spec.second_vehicle_m, shades[1], LABELS["second"])
        objects += parts
        shadows.append(shadow)
        truth.append(_object("second car", LABELS["second"], LANE_WIDTH, spec.second_vehicle_m,
                             2 * _CAR_HALF_WIDTH, _CAR_TOP, config, _CAR_LENGTH))
    if spec.poles:
        objects.append(_PostRow((_POLE_X - _POLE_HALF, _POLE_X + _POLE_HALF), (0.0, _POLE_TOP),
                                _POLE_FIRST + pole_phase, _POLE_LAST, _POLE_PERIOD, _pole_shade,
                                LABELS["roadside"]))
    if spec.guard_rail:
        objects.append(_Rect(0, _RAIL_X, {1: _RAIL_Y, 2: (_RAIL_FIRST, _RAIL_LAST)},
                             _rail_shade(_key(seed_key, _SALT_RAIL), config.focal_px),
                             LABELS["roadside"]))
        objects.append(_PostRow((_RAIL_X - _RAIL_POST_HALF, _RAIL_X + _RAIL_POST_HALF),
                                (0.0, _RAIL_Y[0]), _RAIL_FIRST, _RAIL_LAST, _RAIL_POST_PERIOD,
                                _flat(60.0), LABELS["roadside"]))
    extra, extra_shadows, extra_truth = _clutter(config, spec, seed_key, lead)
    objects += extra
    shadows += extra_shadows
    truth += extra_truth
    objects.append(_Ground(config, spec.camera_height_m, seed_key, dash_phase, shadows))
    objects.append(_Treeline(config, seed_key))
    noise = {name: np.random.default_rng(seq) for name, seq in zip(CAMERA_SIDES, noise_seqs,
                                                                    strict=True)}
    return objects, noise, truth


# --- ray casting -----------------------------------------------------------------------------

def _rays(config, du, dv):
    """Ray directions ``(dx, dy, 1)`` of every pixel at the sub-pixel offset ``(du, dv)``."""
    cx, cy = (config.width - 1) / 2, (config.height - 1) / 2
    f = config.focal_px
    u = (np.arange(config.width) + du - cx) / f
    v = -(np.arange(config.height) + dv - cy) / f
    dx, dy = np.meshgrid(u, v)
    return dx.ravel(), dy.ravel()


def _cast(objects, origin, direction):
    """Nearest hit of every ray: ``(t, index)``, ``t = inf`` and ``index = −1`` for none.

    Each object's ``intersect(origin, direction)`` returns the indices of the rays it hits and
    their ``t``, sparse because most objects cover a small part of the image.
    """
    best_t = np.full(direction[0].shape, np.inf)
    best = np.full(direction[0].shape, -1, np.int16)
    for k, obj in enumerate(objects):
        idx, t = obj.intersect(origin, direction)
        closer = t < best_t[idx]
        idx = idx[closer]
        best_t[idx] = t[closer]
        best[idx] = k
    return best_t, best


def _radiance(objects, origin, direction, best_t, best, sky_top_dy):
    dy = direction[1]
    sky = _SKY_HORIZON + (_SKY_TOP - _SKY_HORIZON) * np.clip(dy / sky_top_dy, 0.0, 1.0)
    out = np.where(best < 0, sky, 0.0)
    for k, obj in enumerate(objects):
        m = best == k
        if m.any():
            sub = tuple(np.broadcast_to(d, m.shape)[m] for d in direction)
            out[m] = obj.shade(*_hit_point(origin, sub, best_t[m]))
    return out


def _labels(objects, origin, direction, best_t, best):
    out = np.full(best.shape, LABELS["sky"], np.uint8)
    for k, obj in enumerate(objects):
        m = best == k
        if m.any():
            sub = tuple(np.broadcast_to(d, m.shape)[m] for d in direction)
            out[m] = obj.labels(*_hit_point(origin, sub, best_t[m]))
    return out


def render_scene(config, spec=SceneSpec()):
    """Render the left, centre and right images of a road scene with the centre ground truth.

    Parameters
    ----------
    config : StereoConfig
        Frame size (``width``, ``height``), ``focal_px`` and ``baseline_m``.
    spec : SceneSpec
        The scene; the same spec always gives the same arrays.

    Returns
    -------
    Scene
        The three ``uint8`` images and the ground truth of the centre camera's pixel centres.

    Notes
    -----
    Each image pixel is the mean radiance of four rays at ``(±0.25, ±0.25)`` from its centre,
    times ``spec.illumination``, plus Gaussian noise of ``spec.noise_sigma`` drawn from a
    separate stream per camera, rounded and clipped to 0 … 255.
    """
    if not isinstance(config, StereoConfig):
        raise TypeError(f"config must be a StereoConfig, not {type(config).__name__}")
    if not isinstance(spec, SceneSpec):
        raise TypeError(f"spec must be a SceneSpec, not {type(spec).__name__}")
    objects, noise, object_truth = _build(config, spec)
    h, w = config.height, config.width
    f, baseline = config.focal_px, config.baseline_m
    sky_top_dy = max((h - 1) / 2, 0.5) / f

    subsamples = [_rays(config, du, dv) for du in (-0.25, 0.25) for dv in (-0.25, 0.25)]
    dx = np.concatenate([s[0] for s in subsamples])
    dy = np.concatenate([s[1] for s in subsamples])
    direction = (dx, dy, np.ones_like(dx))
    images = {}
    for name, side in CAMERA_SIDES.items():
        origin = (side * baseline, spec.camera_height_m, 0.0)
        best_t, best = _cast(objects, origin, direction)
        radiance = _radiance(objects, origin, direction, best_t, best, sky_top_dy)
        radiance = radiance.reshape(4, h, w).mean(axis=0) * spec.illumination
        if spec.noise_sigma > 0:
            radiance = radiance + noise[name].normal(0.0, spec.noise_sigma, (h, w))
        images[name] = np.clip(np.rint(radiance), 0, 255).astype(np.uint8)

    cdx, cdy = _rays(config, 0.0, 0.0)
    direction = (cdx, cdy, np.ones_like(cdx))
    origin = (0.0, spec.camera_height_m, 0.0)
    best_t, best = _cast(objects, origin, direction)
    labels = _labels(objects, origin, direction, best_t, best).reshape(h, w)
    depth = best_t.reshape(h, w)
    with np.errstate(divide="ignore"):
        disparity = np.where(np.isinf(depth), 0.0, f * baseline / depth)

    def disparity_of(distance):
        return None if distance is None else float(f * baseline / distance)

    rows, cols = np.nonzero(labels == LABELS["lead"])
    bbox = None if rows.size == 0 else [int(cols.min()), int(rows.min()),
                                        int(cols.max()) + 1, int(rows.max()) + 1]
    visible = None
    if spec.lead_distance_m is not None:
        # The lead vehicle alone: the pixels it would cover were nothing in front of it.
        alone = [o for o in objects if getattr(o, "label", None) == LABELS["lead"]]
        whole = int((_cast(alone, origin, direction)[1] >= 0).sum())
        visible = round(rows.size / whole, 4) if whole else 0.0
    truth = {
        "lead_distance_m": None if spec.lead_distance_m is None else float(spec.lead_distance_m),
        "lead_disparity": disparity_of(spec.lead_distance_m),
        "second_vehicle_m": (None if spec.second_vehicle_m is None
                             else float(spec.second_vehicle_m)),
        "second_disparity": disparity_of(spec.second_vehicle_m),
        "lead_bbox": bbox,
        "lead_visible": visible,
        "objects": object_truth,
        "spec": spec.to_dict(),
        "config": config.to_dict(),
    }
    return Scene(left=images["left"], center=images["center"], right=images["right"],
                 depth=depth.astype(np.float32), disparity=disparity.astype(np.float32),
                 labels=labels, truth=truth)


def write_scene(scene, out_dir, *, maps=True):
    """Write a scene to a directory, creating it and its parents as needed.

    Writes ``left.png``, ``center.png`` and ``right.png`` (8-bit gray), ``truth.json`` (indent
    2) and, with ``maps``, ``truth_disparity.npy`` (``float32``) and ``truth_labels.npy``
    (``uint8``).

    Parameters
    ----------
    scene : Scene
        What :func:`render_scene` returned.
    out_dir : str or os.PathLike
        The directory.
    maps : bool
        Also write the two ground-truth maps (a sequence leaves them out: 320 kB a frame at
        256 × 256).

    Raises
    ------
    OSError
        An image could not be written.
    """
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    for name in CAMERA_SIDES:
        path = out / f"{name}.png"
        if not cv2.imwrite(str(path), np.ascontiguousarray(getattr(scene, name))):
            raise OSError(f"could not write {path}")
    (out / "truth.json").write_text(json.dumps(scene.truth, indent=2) + "\n")
    if maps:
        np.save(out / "truth_disparity.npy", scene.disparity)
        np.save(out / "truth_labels.npy", scene.labels)
