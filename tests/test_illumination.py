"""Sobel-Ratio's point (§4.2, docs/model.md §1.1): edges in bright regions do not depend on the
light.

The same image at full and at half intensity goes through the thinning with the Sobel-Ratio PROM
and with a plain-Sobel PROM; in the bright regions (where both column sums stay above the dark
level at half light, so the ratio applies) the Sobel-Ratio edge map barely changes, Sobel's does.
Data: the Tsukuba centre view (Scharstein & Szeliski, IJCV 2002; University of Tsukuba).
"""

import numpy as np
import pytest

from trinocular.hdl.config import StereoConfig
from trinocular.hdl.tables import gradient_table, sobel_table
from trinocular.sim import model
from trinocular.sim.scenes.road import SceneSpec, render_scene

CONFIG = StereoConfig()


def edge_agreement(image, table, threshold):
    """Jaccard index of the edge maps at full and half light, inside the bright region."""
    config = CONFIG.replace(gradient_threshold=threshold,
                            width=image.shape[1], height=image.shape[0])
    half = image // 2
    maps = []
    for img in (image, half):
        pos, neg = model.thin(model.gradient(img, config, table), config)
        maps.append(pos | neg)
    left, right = model.column_sums(half)
    bright = (np.maximum(left, right) >> 3) >= config.dark_level
    full, dim = maps[0] & bright, maps[1] & bright
    return (full & dim).sum() / (full | dim).sum()


@pytest.mark.parametrize("threshold", [6, 12, 20])
def test_sobel_ratio_edges_survive_half_the_light(tsukuba, threshold):
    _, center, _, _ = tsukuba
    ratio = edge_agreement(center, gradient_table(CONFIG), threshold)
    sobel = edge_agreement(center, sobel_table(CONFIG), threshold)
    print(f"T={threshold}: Jaccard full vs half light, Sobel-Ratio {ratio:.3f}, Sobel {sobel:.3f}")
    # Measured: Sobel-Ratio 0.86–0.88, Sobel 0.49–0.59.
    assert ratio >= 0.80
    assert sobel <= 0.65
    assert ratio - sobel >= 0.2


def test_same_on_a_road_scene():
    scene = render_scene(CONFIG, SceneSpec(lead_distance_m=15.0, noise_sigma=0.0))
    ratio = edge_agreement(scene.center, gradient_table(CONFIG), CONFIG.gradient_threshold)
    sobel = edge_agreement(scene.center, sobel_table(CONFIG), CONFIG.gradient_threshold)
    print(f"road scene: Sobel-Ratio {ratio:.3f}, Sobel {sobel:.3f}")
    assert ratio > sobel + 0.1
