"""Clutter: what real roads have and the clean scene lacks (``SceneSpec.clutter``).

Fence and lamp posts at regular spacing on both sides, buildings and trees towards the horizon,
an overhead gantry, vehicles in the next lanes, a second vehicle behind the lead one and shadows
across the road; drawn from a random stream of their own (``SeedSequence((seed,
CLUTTER_STREAM))``), so that a clean scene is the same with and without this module.
"""

import numpy as np

from .world import (
    BODY_SHADES,
    CAR_HALF_WIDTH,
    CAR_LENGTH,
    CLUTTER_STREAM,
    DASH_X,
    LABELS,
    LANE_WIDTH,
    MAX_DISTANCE,
    SALT_BUILDING,
    VEHICLE_KINDS,
    VERGE,
    PostRow,
    Rect,
    building_shade,
    flat_shade,
    roadside_block,
    texture_key,
    tree_shade,
    truth_entry,
    vehicle_parts,
)

__all__ = ["clutter"]


def clear_of(placed, x, z, half, length):
    """Whether a vehicle at ``(x, z)`` of that half width and length overlaps none of
    ``placed``, ``(x, z, half width, length)`` each: apart sideways, or one wholly behind."""
    return all(abs(x - px) >= half + ph or z - pz >= pl or pz - z >= length
               for px, pz, ph, pl in placed)


def clutter(config, spec, seed_key, lead):
    """Objects, shadows and truth entries of ``spec.clutter`` (module docstring, *Clutter*).

    Drawn from a random stream of their own, so that the clean scene of a seed is the same
    with and without clutter. ``lead`` is ``(x, z, half width, length)`` of the lead vehicle,
    or None.
    """
    objects, shadows, truth = [], [], []
    if spec.clutter == "none":
        return objects, shadows, truth
    heavy = spec.clutter == "heavy"
    rng = np.random.default_rng(np.random.SeedSequence((spec.seed, CLUTTER_STREAM)))
    roadside = LABELS["roadside"]
    structure = LABELS["structure"]

    # Regularly spaced posts on both sides: fence posts every 2.5 m (1 m in heavy clutter,
    # a second fence further out), lamp posts every 30 m; they converge at the vanishing point.
    fences = [(-7.5, 2.5), (7.8, 2.5)] + ([(-9.0, 1.0), (9.5, 1.5)] if heavy else [])
    for x, period in fences:
        first = float(rng.uniform(3.0, 3.0 + period))
        objects.append(PostRow((x - 0.05, x + 0.05), (0.0, 1.1), first, 200.0, period,
                                flat_shade(float(rng.uniform(30.0, 60.0))), roadside))
        truth.append(truth_entry("fence posts", roadside, x, first, 0.1, 1.1, config))
    for x in (-8.5, 8.5):
        first = float(rng.uniform(10.0, 40.0))
        objects.append(PostRow((x - 0.1, x + 0.1), (0.0, 8.0), first, 300.0, 30.0,
                                flat_shade(float(rng.uniform(120.0, 200.0))), roadside))
        truth.append(truth_entry("lamp posts", roadside, x, first, 0.2, 8.0, config))

    # Buildings and trees towards the horizon (nearer ones in heavy clutter).
    count, z_near = (12, 25.0) if heavy else (6, 60.0)
    for k in range(count):
        side = 1 if k % 2 else -1
        inner = float(rng.uniform(11.0, 30.0))
        width, depth = float(rng.uniform(4.0, 20.0)), float(rng.uniform(5.0, 20.0))
        z0 = float(rng.uniform(z_near, 400.0))
        x0, x1 = (inner, inner + width) if side > 0 else (-inner - width, -inner)
        key = texture_key(seed_key, SALT_BUILDING + 1 + k)
        if rng.random() < 0.5:
            top = float(rng.uniform(4.0, 18.0))
            base = float(rng.uniform(90.0, 190.0))
            win_w, win_h = float(rng.uniform(1.5, 3.0)), float(rng.uniform(2.5, 3.5))
            objects += roadside_block(x0, x1, z0, z0 + depth, top,
                              building_shade(key, base, win_w, win_h, 0),
                              building_shade(key, 0.85 * base, win_w, win_h, 2), structure)
            truth.append(truth_entry("building", structure, (x0 + x1) / 2, z0, width, top, config))
        else:
            top = float(rng.uniform(4.0, 10.0))
            objects += roadside_block(x0, x1, z0, z0 + depth, top, tree_shade(key), tree_shade(key),
                              structure)
            truth.append(truth_entry("trees", structure, (x0 + x1) / 2, z0, width, top, config))

    # An overhead gantry with two signs.
    if heavy:
        zg = float(rng.uniform(25.0, 120.0))
        beam = (5.4, 6.2)
        sign_x = float(rng.uniform(-4.0, 1.0))

        def gantry_shade(x, y, z, sign_x=sign_x):
            sign = ((np.abs(x - sign_x) <= 1.5) | (np.abs(x - sign_x - 4.0) <= 1.2)) & (y >= 5.5)
            return np.where(sign, 60.0, 150.0)
        objects.append(Rect(2, zg, {0: (-8.6, 8.6), 1: beam}, gantry_shade, structure, -1))
        for x in (-8.6, 8.2):
            objects.append(Rect(2, zg, {0: (x, x + 0.4), 1: (0.0, beam[0])}, flat_shade(140.0),
                                 structure, -1))
        truth.append(truth_entry("gantry", structure, 0.0, zg, 17.2, beam[1], config))

    # Vehicles in the next lanes, kept clear of the lead vehicle and of each other; in heavy
    # clutter one of them is changing lanes, over the lane line, where it can hide part of the
    # lead vehicle.
    placed = [] if lead is None else [lead]
    if spec.second_vehicle_m is not None:
        placed.append((LANE_WIDTH, spec.second_vehicle_m, CAR_HALF_WIDTH, CAR_LENGTH))
    side = (-1, 1)[int(rng.integers(2))]
    lanes = ([-LANE_WIDTH, LANE_WIDTH, side * DASH_X] if heavy else [side * LANE_WIDTH])
    for lane in lanes:
        kind = str(rng.choice(list(VEHICLE_KINDS)))
        half, top, length = VEHICLE_KINDS[kind]
        x = lane + float(rng.uniform(-0.5, 0.5))
        z = float(rng.uniform(6.0, 90.0))
        shade = float(rng.choice(BODY_SHADES))
        if not clear_of(placed, x, z, half, length):
            continue
        placed.append((x, z, half, length))
        parts, shadow = vehicle_parts(x, z, shade, LABELS["other_vehicle"], kind)
        objects += parts
        shadows.append(shadow)
        truth.append(truth_entry(kind, LABELS["other_vehicle"], x, z, 2 * half, top, config,
                             length))

    # A second vehicle in the ego lane behind the lead one, half the time in heavy clutter.
    if heavy and lead is not None and rng.random() < 0.5:
        kind = str(rng.choice(["van", "truck"]))
        half, top, length = VEHICLE_KINDS[kind]
        x = lead[0] + float(rng.uniform(-0.8, 0.8))
        z = lead[1] + lead[3] + float(rng.uniform(8.0, 30.0))
        if z <= MAX_DISTANCE and clear_of(placed, x, z, half, length):
            parts, shadow = vehicle_parts(x, z, float(rng.choice(BODY_SHADES)),
                                     LABELS["other_vehicle"], kind)
            objects += parts
            shadows.append(shadow)
            truth.append(truth_entry(f"{kind} behind the lead", LABELS["other_vehicle"], x, z,
                                 2 * half, top, config, length))

    # Shadows of trees and bridges across the road.
    for _ in range(int(rng.integers(3, 6)) if heavy else int(rng.integers(1, 3))):
        z0 = float(rng.uniform(6.0, 80.0))
        shadows.append((-VERGE, VERGE, z0, z0 + float(rng.uniform(1.0, 6.0))))
    return objects, shadows, truth
