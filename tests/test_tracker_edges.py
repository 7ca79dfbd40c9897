"""Edge cases of the gap tracker, the three-video input and follow(), found by a review: each
test failed on the code as reviewed and shows the defect it was written for (gains of a large
tracking index, a peak at disparity 0, videos of different frame rates or of odd sizes,
OpenCV's and FFmpeg's own messages on stderr, unchecked truths, the Verilator harness's cycle
budget)."""

import json
import math

import cv2
import numpy as np
import pytest

from trinocular.hdl.config import StereoConfig
from trinocular.hdl.tables import distance_table
from trinocular.hdl.tracker import TrackerParams, alpha_beta, tracker_tables
from trinocular.sim import api, cli
from trinocular.sim.analysis.track import FixedTracker, follow
from trinocular.sim.gateware import verilated
from trinocular.sim.gateware.units import run_tracker
from trinocular.sim.result import StereoResult
from trinocular.sim.scenes.sequence import Motion, read_sequence, write_sequence

from helpers import assert_fails, call

CONFIG = StereoConfig()
CAMERAS = ("left", "center", "right")


def _write_video(path, frames, size=(64, 48), fps=10, images=None):
    writer = cv2.VideoWriter(str(path), cv2.VideoWriter_fourcc(*"FFV1"), fps, size,
                             isColor=False)
    assert writer.isOpened()
    rng = np.random.default_rng(3)
    for k in range(frames):
        writer.write(images[k] if images is not None else
                     rng.integers(0, 256, (size[1], size[0]), dtype=np.uint8))
    writer.release()
    return path


# --- gains of a large tracking index (alpha_beta without cancellation) ---

def _kalata(lam):
    """Kalata's gains, with r in its cancellation-free form 4 / (4 + λ + √(λ² + 8λ))."""
    r = 4 / (4 + lam + math.sqrt(lam * lam + 8 * lam)) if lam < 1e150 else 0.0
    return 1 - r * r, 2 * (1 - r) ** 2


@pytest.mark.parametrize("lam", [9.511957285106166e16, 100447702950.00331, 1e160])
def test_alpha_beta_of_a_large_tracking_index(lam):
    # (4 + λ − √(8λ + λ²)) / 4 subtracts two nearly equal numbers: at λ ≈ 1e17 r comes out
    # as −4 (α = −15, β = 18), at 1e11 β is 1 − 2⁻¹⁶ short of 2 in the table, and past 1e154
    # λ² overflows (α = −inf, β = nan).
    alpha, beta = alpha_beta(lam)
    want_alpha, want_beta = _kalata(lam)
    assert 0 <= alpha <= 1 and 0 <= beta <= 2
    assert round(alpha * 65536) == round(want_alpha * 65536)
    assert round(beta * 65536) == round(want_beta * 65536)


def test_the_tables_hold_gains_in_range_for_a_small_sigma():
    tables = tracker_tables(CONFIG, TrackerParams(sigma_disparity_px=1e-19, max_age=0))
    assert tables["alpha"].min() >= 0 and tables["alpha"].max() <= 1 << 16
    assert tables["beta"].max() <= 2 << 16


def test_the_unit_equals_the_model_for_a_small_sigma():
    # A valid TrackerParams (any positive sigma): the tables then hold negative α, which the
    # unit's unsigned gain field takes as a huge positive one, while the model takes max(α,
    # START_ALPHA) and so START_ALPHA: their outputs part on the fourth frame.
    params = TrackerParams(sigma_disparity_px=1e-19, max_age=0)
    distance = distance_table(CONFIG)

    def frame(d, cm=None):
        return {"found": 1, "fault": 0, "disparity": d, "elapsed": 1,
                "distance_cm": int(distance[d]) if cm is None else cm}

    inputs = [frame(5), frame(5, 955), frame(5, 948), frame(5, 940), frame(5, 930)]
    model = FixedTracker(CONFIG, params)
    expected = [model.update(**item)[0] for item in inputs]
    assert [o for o, _ in run_tracker(CONFIG, params, inputs)] == expected


@pytest.mark.parametrize("flag", [["--sigma-accel", "1e160"], ["--sigma-disparity", "1e-160"]])
def test_track_fixed_with_an_extreme_sigma_is_no_traceback(tmp_path, capsys, flag):
    videos = [_write_video(tmp_path / f"{c}.mkv", 2) for c in CAMERAS]
    status, _, err = call(capsys, "track", *videos, "--backend", "numpy", "--max-disparity",
                          "12", "--filter", "fixed", *flag, "--out", tmp_path / "out")
    # Extreme filter constants still give a track of every frame: no overflow, no traceback.
    assert "Traceback" not in err and status == 0, err
    rows = (tmp_path / "out" / "track.csv").read_text().splitlines()
    assert len(rows) == 3 and rows[1].split(",")[2] == "1"      # header, two frames, found


# --- a vehicle found at disparity 0 (beyond range) is no measurement ---

@pytest.mark.parametrize("fixed", [False, True], ids=["kalman", "fixed"])
def test_follow_takes_a_result_found_at_disparity_zero(fixed):
    # With min_disparity 0 the post filter reports found=True, d=0 (a peak at infinity). The
    # gateware tracker takes d = 0 as no measurement; the float Tracker raises ValueError and
    # FixedTracker.estimate divides by zero.
    config = StereoConfig(min_disparity=0, lane_half_width_m=None)
    at_zero = StereoResult(config=config, backend="numpy", maps={}, nearest_step=0,
                           found=True, peak_count=500, distance_cm=0)
    rows = follow([at_zero], TrackerParams(), fixed=fixed)
    assert rows[0].estimate.filtered_distance_m is None


def _far_edges():
    """A triplet of one image of vertical edges, the same in all three cameras: every edge
    matches at d = 0."""
    rng = np.random.default_rng(1)
    config = StereoConfig(width=64, height=48, max_disparity=12, min_disparity=0,
                          lane_half_width_m=None)
    for _ in range(20):
        cols = np.zeros(64)
        for x in sorted(rng.choice(np.arange(4, 60), 14, replace=False)):
            cols[x:] = rng.integers(0, 256)
        image = np.tile(cols, (48, 1)).astype(np.uint8)
        result = api.run(config, image, image, image, backend="numpy")
        if result.found and result.nearest_disparity == 0:
            return image
    raise AssertionError("no image with its peak at d = 0")


@pytest.mark.parametrize("filter_", ["kalman", "fixed"])
def test_track_of_a_peak_at_disparity_zero_is_no_traceback(tmp_path, capsys, filter_):
    image = _far_edges()
    videos = [_write_video(tmp_path / f"{c}.mkv", 3, images=[image] * 3) for c in CAMERAS]
    status, _, err = call(capsys, "track", *videos, "--backend", "numpy", "--max-disparity",
                          "12", "--min-disparity", "0", "--lane-half-width-m", "none",
                          "--filter", filter_, "--out", tmp_path / "out")
    assert "Traceback" not in err and status == 0, err


# --- three videos of different frame rates are refused ---

def test_track_rejects_videos_of_different_frame_rates(tmp_path, capsys):
    videos = [_write_video(tmp_path / f"{c}.mkv", 4, fps=25 if c == "left" else 10)
              for c in CAMERAS]
    assert_fails(capsys, ["track", *videos, "--backend", "numpy", "--max-disparity", "12",
                          "--out", tmp_path / "out"], "left.mkv")
    assert not (tmp_path / "out").exists()


# --- odd-sized frames survive write_sequence(video=True) ---

def test_videos_of_an_odd_width_hold_every_pixel(tmp_path):
    config = StereoConfig(width=65, height=48, max_disparity=12)
    write_sequence(tmp_path / "seq", config, Motion("constant", 20.0), 1, video=True)
    (frames,) = list(read_sequence(tmp_path / "seq").triplets())
    assert [image.shape for image in frames] == [(48, 65)] * 3


def test_track_reads_its_own_odd_sized_videos(tmp_path, capsys):
    status, _, err = call(capsys, "scene", "--sequence", "constant", "--frames", "2", "--video",
                          "--width", "65", "--height", "45", "--lanes", "5", "--max-disparity",
                          "12", "--out", tmp_path / "seq")
    assert status == 0, err
    status, _, err = call(capsys, "track", tmp_path / "seq", "--backend", "numpy", "--out",
                          tmp_path / "out")
    assert status == 0, err


# --- only the one error line on stderr (OpenCV's and FFmpeg's own messages silenced) ---

@pytest.mark.parametrize("bad", ["text", "truncated"])
def test_a_bad_video_ends_with_one_line_on_stderr(tmp_path, capfd, bad):
    # capsys (the existing tests' `call`) sees only Python's sys.stderr; OpenCV's "[ WARN:0@…]
    # global cap.cpp:212 open VIDEOIO(FFMPEG) …" and FFmpeg's "[matroska,webm @ 0x…] File
    # ended prematurely" go to file descriptor 2, so a user sees several lines.
    videos = [_write_video(tmp_path / f"{c}.mkv", 4) for c in CAMERAS]
    if bad == "text":
        videos[0].write_text("not a video\n")
    else:
        data = videos[0].read_bytes()
        videos[0].write_bytes(data[:len(data) // 2])
    try:
        status = cli.main([str(a) for a in ["track", *videos, "--backend", "numpy",
                                            "--max-disparity", "12", "--out", tmp_path / "out"]])
    except SystemExit as exc:
        status = exc.code
    err = capfd.readouterr().err
    assert status == 2
    lines = err.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("trinocular track: error: "), err


# --- sequence.json's truths are checked ---

@pytest.mark.parametrize("truths", [[1, 2], [{"true_distance_m": "far"},
                                             {"true_distance_m": [1]}]], ids=["int", "string"])
def test_track_of_a_video_folder_with_bad_truths(tmp_path, capsys, truths):
    status, _, err = call(capsys, "scene", "--sequence", "constant", "--frames", "2", "--video",
                          "--width", "64", "--height", "48", "--max-disparity", "12", "--out",
                          tmp_path / "seq")
    assert status == 0, err
    summary = json.loads((tmp_path / "seq" / "sequence.json").read_text())
    summary["truths"] = truths
    (tmp_path / "seq" / "sequence.json").write_text(json.dumps(summary))
    status, _, err = call(capsys, "track", tmp_path / "seq", "--backend", "numpy", "--out",
                          tmp_path / "out")
    assert "Traceback" not in err and status == 2, err
    assert not (tmp_path / "out").exists()


# --- the Verilator tracker harness's cycle budget covers long idle gaps ---

def test_verilated_tracker_takes_long_gaps_as_the_amaranth_driver_does():
    # max_cycles = 64·count + 1000 in tracker_harness.cpp leaves about 3 cycles an input
    # beyond the 61 of a handshake and its output; idle gaps of up to 255 cycles (gaps = 0.99:
    # about 99) run out of it. drive.run_tracker takes the same inputs.
    distance = distance_table(CONFIG)
    inputs = [{"found": 1, "fault": 0, "disparity": 10, "distance_cm": int(distance[10]),
               "elapsed": 1}] * 60
    want = [o for o, _ in run_tracker(CONFIG, TrackerParams(), inputs, gaps=0.99)]
    got = verilated.run_tracker(CONFIG, TrackerParams(), inputs, gaps=0.99, quiet=True)
    assert [o for o, _ in got] == want
