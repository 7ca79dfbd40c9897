"""Shared fixtures: the Tsukuba data (the set the package carries), the small configuration."""

import os
import tempfile
from pathlib import Path

import numpy as np
import pytest
from hypothesis import settings

from trinocular.hdl.config import StereoConfig
from trinocular.sim.scenes import tsukuba as tsukuba_set

# helpers.py (checks the test modules share) is imported, not collected: have pytest rewrite its
# asserts too, so that a failing check shows its values as in a test module.
pytest.register_assert_rewrite("helpers")

#: The Tsukuba set (Scharstein & Szeliski, IJCV 47(1/2/3):7–42, 2002; University of Tsukuba
#: multiview database), from the package or $TRINOCULAR_DATA/tsukuba.
TSUKUBA = tsukuba_set.default_folder()

# The property tests' long profile (`pytest tests/test_fuzz.py --hypothesis-profile long`, before
# a release): ten times the examples, random rather than derandomized, larger frames and up to
# eight disparities a cycle (tests/test_fuzz.py reads it). CI runs the default profile.
settings.register_profile("long", max_examples=1000)

# Verilator builds of this test run go to one folder that every test and worker shares (and the
# commands they start inherit), not to the user's cache.
os.environ.setdefault("TRINOCULAR_CACHE",
                      str(Path(tempfile.gettempdir()) / f"trinocular-tests-{os.getuid()}"))


def tsukuba_triplet(step=1):
    """(left, center, right, truth) of the Tsukuba set's 256 × 256 window, centre col3,
    ``step`` views each side; ``truth`` is the centre's disparity in pixels (0 = unknown)."""
    return tsukuba_set.triplet(tsukuba_set.load(TSUKUBA), step)


@pytest.fixture(scope="session")
def tsukuba():
    return tsukuba_triplet(1)


@pytest.fixture
def small_config():
    return SMALL


#: The small frame the Amaranth-simulator tests use (32 × 24, Dmax 8: the simulator runs about
#: ten thousand cycles a second), with the half preset's rules (the defaults' matching; their
#: geometry check, for 256-row road scenes, is tested on frames of its own).
SMALL = StereoConfig.preset("half", width=32, height=24, max_disparity=8)
#: The same with the paper's rule (whole pixels, ``StereoConfig.preset("paper")``).
SMALL_PAPER = StereoConfig.preset("paper", width=32, height=24, max_disparity=8)


def small_triplets():
    """Three 32 × 24 triplets for gateware tests: random pixels, a road scene, Tsukuba.

    The road scene is a 256 × 256 render cut down around the lead vehicle, 30 m ahead (d = 6.4); the
    Tsukuba patch is cut from the col2/3/4 window, where the lamp and the head stand.
    """
    from trinocular.sim.scenes.road import SceneSpec, render_scene

    rng = np.random.default_rng(7)
    random = tuple(rng.integers(0, 256, (SMALL.height, SMALL.width), dtype=np.uint8)
                   for _ in range(3))
    scene = render_scene(StereoConfig(), SceneSpec(lead_distance_m=30.0, seed=3))
    x0, y0, x1, y1 = scene.truth["lead_bbox"]
    cy = (y0 + y1) // 2
    rows = slice(cy - SMALL.height // 2, cy + SMALL.height // 2)
    cols = slice(x0 - 10, x0 - 10 + SMALL.width)  # its left side, 10 px in
    road = tuple(img[rows, cols] for img in (scene.left, scene.center, scene.right))
    left, center, right, _ = tsukuba_triplet(1)
    rows, cols = slice(100, 100 + SMALL.height), slice(100, 100 + SMALL.width)
    tsukuba = tuple(img[rows, cols] for img in (left, center, right))
    return {"random": random, "road": road, "tsukuba": tsukuba}


@pytest.fixture(scope="session")
def small_images():
    """``{"random" | "road" | "tsukuba": (left, center, right)}``, 32 × 24 each."""
    return small_triplets()


def pytest_report_header(config):
    """Which tier this run is, and how to run the other (docs/testing.md)."""
    if config.option.markexpr == "not slow and not formal":
        return ('the quick tier (plain pytest); the long tier, bitstreams, syntheses, proofs, '
                'full frames and sweeps: pytest -m "slow or formal"')
    return None
