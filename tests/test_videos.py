"""The three-video input of `trinocular track` and `write_sequence(video=True)`: frame rates that
differ are refused, odd-sized frames survive, a bad video is one line on stderr, and the truths
of sequence.json are checked. Each test failed on the code as first reviewed."""

import json

import pytest

from trinocular.hdl.config import StereoConfig
from trinocular.sim import cli
from trinocular.sim.scenes.sequence import Motion, read_sequence, write_sequence

from helpers import CAMERAS, assert_fails, call, write_video


def test_track_rejects_videos_of_different_frame_rates(tmp_path, capsys):
    videos = [write_video(tmp_path / f"{c}.mkv", 4, fps=25 if c == "left" else 10)
              for c in CAMERAS]
    assert_fails(capsys, ["track", *videos, "--backend", "numpy", "--max-disparity", "12",
                          "--out", tmp_path / "out"], "left.mkv")
    assert not (tmp_path / "out").exists()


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


@pytest.mark.parametrize("bad", ["text", "truncated"])
def test_a_bad_video_ends_with_one_line_on_stderr(tmp_path, capfd, bad):
    # capsys (the existing tests' `call`) sees only Python's sys.stderr; OpenCV's "[ WARN:0@…]
    # global cap.cpp:212 open VIDEOIO(FFMPEG) …" and FFmpeg's "[matroska,webm @ 0x…] File
    # ended prematurely" go to file descriptor 2, so a user sees several lines.
    videos = [write_video(tmp_path / f"{c}.mkv", 4) for c in CAMERAS]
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
