"""`trinocular synth` end to end on a small configuration: yosys, nextpnr, the report."""

import json

import pytest

from trinocular.hdl.config import StereoConfig
from trinocular.sim.synth import cycles_per_frame

from test_cli import assert_one_line_error, trinocular

SMALL_FLAGS = ["--width", "32", "--height", "24", "--max-disparity", "8"]
FIELDS = ("device", "target_mhz", "fmax_mhz", "meets_timing", "lut4", "flip_flops",
          "block_rams", "multipliers", "carry_cells", "lut_rams", "utilisation",
          "cycles_per_frame", "frames_per_second", "paper_frames_per_second", "config")


@pytest.fixture(scope="module")
def report(tmp_path_factory):
    out = tmp_path_factory.mktemp("synth")
    proc = trinocular("synth", *SMALL_FLAGS, "--json", out / "report.json", "--keep",
                      out / "work")
    assert proc.returncode == 0, proc.stderr[-3000:]
    return json.loads((out / "report.json").read_text()), proc, out


def test_report_has_every_field(report):
    result, _, _ = report
    for field in FIELDS:
        assert field in result, field
    assert result["device"] == "ecp5-25k" and result["target_mhz"] == 100
    assert 10 < result["fmax_mhz"] < 500
    assert result["meets_timing"] == (result["fmax_mhz"] >= 100)
    assert result["lut4"] > 500 and result["flip_flops"] > 200
    # Three 16 384 × 7 PROMs alone need 3 × 7 block RAMs of 18 Kbit (2048 × 9).
    assert result["block_rams"] >= 21
    assert result["utilisation"]["DP16KD"]["used"] == result["block_rams"]


def test_frames_per_second_follow_from_fmax_and_the_cycle_count(report):
    result, _, _ = report
    config = StereoConfig(width=32, height=24, max_disparity=8)
    assert result["cycles_per_frame"] == cycles_per_frame(config)
    assert result["frames_per_second"] == pytest.approx(
        result["fmax_mhz"] * 1e6 / result["cycles_per_frame"], rel=1e-3)
    assert result["config"]["width"] == 32


def test_printed_report_and_kept_logs(report):
    result, proc, out = report
    assert f"Fmax {result['fmax_mhz']:.1f} MHz" in proc.stdout
    assert "frames/s at Fmax (the paper needed 10)" in proc.stdout
    assert "yosys synth_ecp5" in proc.stderr and "nextpnr-ecp5" in proc.stderr
    for name in ("core.v", "core.json", "yosys.log", "nextpnr.log", "report.json"):
        assert (out / "work" / name).exists(), name


def test_bad_arguments_are_one_line_errors(tmp_path):
    assert_one_line_error(trinocular("synth", "--freq", "0"), "--freq must be a positive")
    assert_one_line_error(trinocular("synth", "--json", tmp_path / "no" / "r.json"),
                          "no such directory")
    assert_one_line_error(trinocular("synth", "--device", "ice40"), "invalid choice")
