"""The whole model on synthetic road scenes with ground truth (256 × 256, the default config:
half-pixel disparities; the paper's rule where named)."""

import numpy as np
import pytest

from trinocular.hdl.config import PRESETS, StereoConfig
from trinocular.sim import api
from trinocular.sim.scenes.road import SceneSpec, render_scene

CONFIG = StereoConfig()
PAPER = StereoConfig.preset("paper")


def measure(spec, config=CONFIG):
    scene = render_scene(config, spec)
    return scene, api.run(config, scene.left, scene.center, scene.right)


@pytest.mark.parametrize("preset", PRESETS)
def test_every_preset_measures_the_lead_vehicle_end_to_end(preset):
    # Each preset's rules through the whole model on a road at 256 x 256: the lead vehicle
    # found within one disparity of the truth, and an empty road found empty. (On cluttered
    # roads the paper's and the half preset's rules find phantoms: tests/test_evaluate.py.)
    config = StereoConfig.preset(preset)
    scene, result = measure(SceneSpec(lead_distance_m=25.0, seed=5), config)
    assert result.found and abs(result.nearest_disparity - scene.truth["lead_disparity"]) <= 1
    assert not measure(SceneSpec(lead_distance_m=None, seed=5), config)[1].found


@pytest.mark.parametrize("config", [CONFIG, PAPER], ids=["half", "paper"])
@pytest.mark.parametrize("seed", [0, 1])
@pytest.mark.parametrize("distance", [10.0, 20.0, 40.0])
def test_lead_vehicle_distance_within_one_disparity(distance, seed, config):
    scene, result = measure(SceneSpec(lead_distance_m=distance, seed=seed), config)
    true_d = scene.truth["lead_disparity"]          # pixels, as result.nearest_disparity
    assert result.found, f"no vehicle found at {distance} m"
    assert abs(result.nearest_disparity - true_d) <= 1
    # ±1 px of disparity: the distance lies between f·B/(d+1) and f·B/(d−1).
    fb = config.distance_scale_m
    assert fb / (true_d + 1) <= result.distance_m <= fb / (true_d - 1)
    print(f"{distance:5.1f} m seed {seed}: measured {result.distance_m:.2f} m "
          f"(d = {result.nearest_disparity}, true {true_d:.2f})")


@pytest.mark.parametrize("illumination", [0.5, 0.25])
def test_dusk_scene_still_finds_the_vehicle(illumination):
    scene, result = measure(SceneSpec(lead_distance_m=15.0, illumination=illumination))
    assert result.found and abs(result.nearest_disparity - scene.truth["lead_disparity"]) <= 1


@pytest.mark.parametrize("spec", [
    SceneSpec(lead_distance_m=None, seed=0),
    SceneSpec(lead_distance_m=None, seed=1),
    SceneSpec(lead_distance_m=None, seed=2, second_vehicle_m=25.0),
    SceneSpec(lead_distance_m=None, seed=3, illumination=0.25),
], ids=["empty-0", "empty-1", "next-lane-vehicle", "dusk"])
def test_no_detection_without_a_lead_vehicle(spec):
    _, result = measure(spec)
    assert not result.found and result.distance_m is None
    assert result.matched_pixels > 0            # there are matches: poles, markings, rail


def test_lateral_gate_is_what_ignores_the_next_lane():
    # The vehicle in the next lane is a real object: without the gate the histogram finds it.
    spec = SceneSpec(lead_distance_m=None, seed=2, second_vehicle_m=25.0)
    _, ungated = measure(spec, CONFIG.replace(lane_half_width_m=None))
    assert ungated.found and abs(ungated.nearest_disparity - 640 * 0.3 / 25) <= 1


def test_the_nearer_of_two_vehicles_wins():
    # A lead vehicle at 12 m in front of a second one at 30 m offset into the gate.
    spec = SceneSpec(lead_distance_m=12.0, second_vehicle_m=30.0, seed=4)
    scene, result = measure(spec, CONFIG.replace(lane_half_width_m=None))
    assert result.found and abs(result.nearest_disparity - scene.truth["lead_disparity"]) <= 1
    hist = result.maps["windowed_histogram"]         # one bin a step
    k = CONFIG.steps_per_pixel
    far = round(k * scene.truth["second_disparity"])
    assert hist[far - k:far + k + 1].max() > CONFIG.histogram_threshold  # the far one peaks too


def test_matches_lie_on_the_true_depth():
    scene, result = measure(SceneSpec(lead_distance_m=15.0, seed=5))
    disparity = result.maps["disparity"]            # steps
    lead = (scene.labels == 3) & (disparity >= 0)
    assert lead.sum() > 50
    pixels = CONFIG.disparity_px(disparity[lead].astype(float))
    within = np.mean(np.abs(pixels - scene.disparity[lead]) <= 1)
    print(f"lead-vehicle matches within 1 px of the true disparity: {within:.3f}")
    assert within > 0.65          # measured 0.730 (the rest are nearer false matches, §4.3)


def lead_matches(config, true_d, seeds=(0, 1, 2)):
    """Lead-vehicle pixels matched within 1 px of ``true_d``, summed over ``seeds``."""
    total = 0
    for seed in seeds:
        scene, result = measure(SceneSpec(lead_distance_m=config.distance_scale_m / true_d,
                                          seed=seed), config)
        lead = scene.labels == 3
        pixels = config.disparity_px(result.maps["disparity"].astype(float))
        total += int((lead & (result.maps["disparity"] >= 0) &
                      (np.abs(pixels - true_d) <= 1)).sum())
    return total


def test_parity_blind_spot():
    # docs/model.md §2: left and right edges must be exactly 2d apart, so with the paper's rule
    # a vehicle at a half-integer disparity (odd separation) gets far fewer matches than at
    # integer ones. Measured over seeds 0-2: 171 at d = 10, 99 at d = 10.5, 205 at d = 11.
    at_integer = min(lead_matches(PAPER, 10.0), lead_matches(PAPER, 11.0))
    at_half = lead_matches(PAPER, 10.5)
    print(f"paper's rule, lead matches: half-integer d {at_half}, integer d at least "
          f"{at_integer}")
    assert at_half < 0.75 * at_integer


def test_half_pixel_disparities_close_the_blind_spot():
    # docs/model.md §2.1: the odd separations match too, so d = 10.5 matches about as many
    # lead-vehicle pixels as its whole neighbours (seeds 0-2: 259 at d = 10, 346 at d = 10.5,
    # 302 at d = 11).
    at_integer = min(lead_matches(CONFIG, 10.0), lead_matches(CONFIG, 11.0))
    at_half = lead_matches(CONFIG, 10.5)
    print(f"half-pixel rule, lead matches: d = 10.5 {at_half}, d = 10 or 11 at least "
          f"{at_integer}")
    assert at_half > 0.75 * at_integer
