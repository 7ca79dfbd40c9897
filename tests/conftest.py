"""Shared fixtures: the Tsukuba data (read from ../shared/data beside the checkout)."""

import os
from pathlib import Path

import cv2
import numpy as np
import pytest

from trinocular.hdl.config import StereoConfig

#: The Tsukuba set (Scharstein & Szeliski, IJCV 47(1/2/3):7–42, 2002; University of Tsukuba
#: multiview database). Override the folder with TRINOCULAR_DATA.
DATA = Path(os.environ.get("TRINOCULAR_DATA",
                           Path(__file__).resolve().parents[1].parent / "shared" / "data"))
TSUKUBA = DATA / "tsukuba"

#: The 256 × 256 window of DESIGN.md / the data README: rows 16…271, columns 64…319.
WINDOW = (slice(16, 272), slice(64, 320))


def _gray(path):
    image = cv2.imread(str(path), cv2.IMREAD_COLOR)
    if image is None:
        raise FileNotFoundError(f"Tsukuba data not found at {path}; set TRINOCULAR_DATA")
    return cv2.cvtColor(image, cv2.COLOR_BGR2GRAY)


def tsukuba_triplet(step=1, window=WINDOW):
    """(left, center, right, truth) of the Tsukuba set, centre col3, ``step`` views each side.

    ``truth`` is the centre's ground-truth disparity in pixels for that baseline (0 = unknown).
    """
    cols = {1: (2, 3, 4), 2: (1, 3, 5)}[step]
    left, center, right = (_gray(TSUKUBA / f"scene1.row3.col{c}.ppm")[window] for c in cols)
    raw = cv2.imread(str(TSUKUBA / "truedisp.row3.col3.pgm"), cv2.IMREAD_UNCHANGED)
    truth = raw[window].astype(np.float64) / 16.0 * step
    return left, center, right, truth


@pytest.fixture(scope="session")
def tsukuba():
    return tsukuba_triplet(1)


@pytest.fixture
def small_config():
    return StereoConfig(width=32, height=24, max_disparity=8)
