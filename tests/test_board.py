"""The board top: its UART line against the model for the stored triplet, its LEDs, its Verilog,
its pin assignment and (end to end) the ULX3S bitstream build."""

import json
from pathlib import Path

import numpy as np
import pytest
from amaranth.hdl import Module, Signal
from amaranth.sim import Simulator

from trinocular.hdl.board import (
    DISPARITY_LEDS,
    LED_FOUND,
    LED_WARNING,
    BoardTop,
    OV7670Setup,
    elapsed_value,
    frames_elapsed,
)
from trinocular.hdl.config import StereoConfig
from trinocular.hdl.matcher import FRAME_BITS
from trinocular.sim.flows.build import NAME, board_design, pin_constraints, source_fps
from trinocular.sim.gateware.board import run_board, stored_triplet, watch_board
from trinocular.sim.model import run_model

from helpers import (
    BOARD,
    DISTANCE_M,
    FLOW_TIMEOUT,
    assert_one_line_error,
    expected_lines,
    frame_number,
    trinocular,
)

CONSTRAINTS = Path(__file__).resolve().parents[1] / "constraints"


def leds_of(peak, warning=False):
    """The LEDs after a frame: the step's low six bits, the warning, found."""
    return ((peak.disparity & ((1 << DISPARITY_LEDS) - 1)) | (warning << LED_WARNING) |
            (peak.found << LED_FOUND))


@pytest.fixture(scope="module")
def board_run():
    images = stored_triplet(BOARD, DISTANCE_M)
    board = BoardTop(BOARD, test_images=images, baud_divisor=4)
    return images, watch_board(board, lines=2)


def test_uart_lines_are_the_models_result(board_run):
    images, run = board_run
    first, second = run["lines"]
    # Every result the core reported has its line (the UART is faster than the frames).
    frames = [frame for frame, _ in run["reported"]]
    assert [frame_number(line) for line in run["lines"]] == frames[:2]
    (want, _, peak), (then, track, _) = expected_lines(BOARD, frames[:2], [images])
    assert peak.found                       # a line with numbers in it
    assert first == want
    # The next frame the core takes is a later one of the same triplet: the same result, and
    # the tracker's second measurement: a speed of zero, no time to collision.
    assert frames[1] > 1
    assert second == then
    assert (track.speed_cms, track.ttc_ds) == (0, None)
    assert second.endswith(", +00000 cm/s, ttc --.- s\r\n")


@pytest.mark.slow                       # a second board run, the half preset
def test_uart_line_with_half_disparities():
    # The line gives the peak in pixels, d.0 or d.5 (here 3.0: the vehicle is at d = 3.33).
    config = BOARD.replace(half_disparities=True)
    images = stored_triplet(config, DISTANCE_M)
    board = BoardTop(config, test_images=images, baud_divisor=4)
    text, leds = run_board(board, lines=1)
    [(want, _, peak)] = expected_lines(config, [1], [images])
    assert peak.found and text == want
    assert f"d {peak.disparity // 2}.{5 * (peak.disparity % 2)}, " in text
    assert leds == leds_of(peak)            # the step, and found


def test_leds_show_the_nearest_disparity_and_found(board_run):
    images, run = board_run
    peak = run_model(BOARD, *images).peak
    assert run["leds"] == [leds_of(peak)] * 2       # no time to collision: no warning


#: An approach at 1 m a frame (5 m/s at 5 frames/s) from 15 m, as the test source plays it,
#: in a frame narrower than BOARD's (the model still finds the vehicle in each) for a shorter
#: simulation.
APPROACH = BOARD.replace(width=40, height=24)
APPROACH_M = (15.0, 14.0, 13.0, 12.0, 11.0)
APPROACH_FPS = 5.0


@pytest.mark.slow                       # the board through a sequence of frames
def test_approach_gives_the_models_speed_time_to_collision_and_warning():
    # The core takes every other frame of the source (each frame ends after the next has
    # begun): the tracker sees frames 1, 3, 5 with the frames between as misses.
    triplets = [stored_triplet(APPROACH, d) for d in APPROACH_M]
    board = BoardTop(APPROACH, test_images=triplets, baud_divisor=4, fps=APPROACH_FPS)
    run = watch_board(board, lines=3)
    frames = [frame for frame, _ in run["reported"]][:3]
    assert frames == [1, 3, 5]
    assert [frame_number(line) for line in run["lines"]] == frames
    want = expected_lines(APPROACH, frames, triplets, fps=APPROACH_FPS)
    assert run["lines"] == [line for line, _, _ in want]
    tracks = [track for _, track, _ in want]
    # The model's approach: a speed from the second measurement, a time to collision above
    # the 2 s threshold, then one below it; LED 6 warns on the last alone.
    assert tracks[0].speed_cms is None and tracks[1].ttc_ds > 20 > tracks[2].ttc_ds
    assert [track.warning for track in tracks] == [False, False, True]
    assert run["leds"] == [leds_of(peak, track.warning) for _, track, peak in want]


def test_frames_elapsed_counts_modulo_256_up_to_15():
    assert [frames_elapsed(f, last) for f, last in
            ((1, 0), (3, 1), (0, 255), (2, 250), (17, 1), (200, 1), (5, 5))] == \
        [1, 2, 1, 8, 15, 15, 0]


def test_the_boards_elapsed_is_frames_elapsed():
    # The gateware's expression (what BoardTop gives the tracker) against the function the
    # model's side uses, for every frame number after a few last ones (wrap, cap, zero).
    m = Module()
    frame, last = Signal(FRAME_BITS), Signal(FRAME_BITS)
    elapsed = Signal(8)
    m.d.comb += elapsed.eq(elapsed_value(frame, last))
    seen = []

    async def testbench(ctx):
        for before in (0, 1, 128, 250, 255):
            for number in range(1 << FRAME_BITS):
                ctx.set(last, before)
                ctx.set(frame, number)
                seen.append((number, before, ctx.get(elapsed)))

    sim = Simulator(m)
    sim.add_testbench(testbench)
    sim.run()
    assert len(seen) == 5 * 256
    assert [e for _, _, e in seen] == [frames_elapsed(f, b) for f, b, _ in seen]


def test_no_vehicle_line():
    rng = np.random.default_rng(0)
    config = StereoConfig(width=32, height=24, max_disparity=8)
    flat = tuple(np.full((24, 32), 90, np.uint8) + rng.integers(0, 2, (24, 32), dtype=np.uint8)
                 for _ in range(3))
    text, leds = run_board(BoardTop(config, test_images=flat, baud_divisor=4))
    assert text == "frame 001: no vehicle, ------ cm/s, ttc --.- s\r\n"
    assert leds == 0


def test_test_images_must_fit_the_configuration():
    with pytest.raises(TypeError, match=r"^Test images must be 32 x 48 \(height x width\) like "
                                        r"the configuration, not 24 x 32$"):
        BoardTop(BOARD, test_images=stored_triplet(StereoConfig(width=32, height=24,
                                                                max_disparity=8)))


def test_run_board_needs_the_test_source():
    with pytest.raises(TypeError, match="BoardTop with test images"):
        run_board(BoardTop(BOARD))


def test_verilog_of_the_board_top(tmp_path):
    out = tmp_path / "board.v"
    proc = trinocular("verilog", "--unit", "board", "--width", "32", "--height", "24",
                      "--max-disparity", "8", "-o", out)
    assert proc.returncode == 0, proc.stderr
    text = out.read_text()
    header = text[text.index("module trinocular_board("):].split(";", 1)[0]
    for port in ("tx", "leds", "left__pclk", "center__fv", "right__lv", "left__data", "clk",
                 "rst"):
        assert port in header, port


def test_pin_assignment_file_is_what_the_build_writes():
    committed = (CONSTRAINTS / "ulx3s.lpf").read_text()
    committed = "\n".join(line for line in committed.splitlines()
                          if not line.lstrip().startswith("#"))
    assert committed.strip() == pin_constraints(BOARD).strip()
    # Three cameras of eleven pins on the GPIO header, the UART's tx, eight LEDs, the clock.
    assert committed.count('LOCATE COMP "camera_') == 33
    assert 'LOCATE COMP "uart_0__tx' in committed


@pytest.mark.slow
def test_build_writes_a_bitstream_that_should_print_the_models_line(tmp_path):
    out = tmp_path / "build"
    proc = trinocular("build", "--board", "ulx3s", "--preset", "half", "--width", "48",
                      "--height", "32", "--max-disparity", "8", "--focal-px", "150",
                      "--distance", "15", "--out", out, timeout=FLOW_TIMEOUT)
    assert proc.returncode == 0, proc.stderr[-3000:]
    bitstream = out / "trinocular_ulx3s.bit"
    assert bitstream.stat().st_size > 100_000            # an LFE5U-85F image, compressed
    report = json.loads((out / "build.json").read_text())
    [(want, _, _)] = expected_lines(BOARD, [1], [stored_triplet(BOARD, DISTANCE_M)])
    assert report["expected_line"] == want.rstrip("\r\n")
    assert report["expected_line"] in proc.stdout
    assert report["fmax_mhz"] >= report["clock_mhz"] == 25
    for step in ("yosys synth_ecp5", "nextpnr-ecp5", "ecppack"):
        assert step in proc.stderr, step


@pytest.mark.slow
def test_ov7670_build_runs_at_100_mhz(tmp_path):
    out = tmp_path / "build"
    proc = trinocular("build", "--board", "ulx3s", "--source", "cameras", "--camera", "ov7670",
                      "--preset", "half", "--width", "48", "--height", "32",
                      "--max-disparity", "8", "--out", out, timeout=FLOW_TIMEOUT)
    assert proc.returncode == 0, proc.stderr[-3000:]
    assert (out / "trinocular_ulx3s.bit").stat().st_size > 100_000
    report = json.loads((out / "build.json").read_text())
    assert (report["camera"], report["config"]["matcher"]) == ("ov7670", "streaming")
    assert report["fmax_mhz"] >= report["system_clock_mhz"] == 100
    assert report["utilisation"]["EHXPLLL"]["used"] == 1


def test_build_errors_are_one_line(tmp_path):
    (tmp_path / "file").write_text("")
    assert_one_line_error(trinocular("build", "--out", tmp_path / "file"),
                          "exists and is not a directory")
    assert_one_line_error(trinocular("build", "--distance", "0"), "--distance must be")
    assert_one_line_error(trinocular("build", "--source", "usb"), "invalid choice")
    assert_one_line_error(trinocular("build", "--fps", "300"),
                          "--fps must be within 1/256 … 255 for the fixed-point tracker, not 300")
    assert_one_line_error(trinocular("build", "--fps", "0"),
                          "--fps must be a positive number, not 0")
    assert_one_line_error(trinocular("build", "--ttc-warning", "-1"),
                          "--ttc-warning must be a number of seconds within 0 … 100, not -1")


def test_the_board_designs_track_at_their_sources_frame_rates():
    # The test source: 25 MHz over 4 clocks a pixel, (256 + 8) × (256 + 2) pixels a frame (a
    # 48 × 32 one would be 3283/s: the tracker's most, 255); the OV7670s: 12.5 MHz PCLK over
    # 510 × 1568 a frame; parallel cameras: the default 10.
    assert source_fps(StereoConfig()) == 25e6 / (4 * 264 * 258)
    rates = {(source, camera): board_design(BOARD, source=source, camera=camera)[1].board.fps
             for source, camera in (("test", "parallel"), ("cameras", "ov7670"),
                                    ("cameras", "parallel"))}
    assert rates == {("test", "parallel"): 255, ("cameras", "ov7670"): 12.5e6 / (510 * 1568),
                     ("cameras", "parallel"): 10.0}
    board = board_design(BOARD, fps=7.5, ttc_warning_s=1.5)[1].board
    assert (board.tracker_params.fps, board.ttc.warning_ds) == (7.5, 15)


def test_the_ov7670_board_design_has_the_sensors_pins_and_the_pll():
    platform, top, images = board_design(BOARD, source="cameras", camera="ov7670")
    assert images is None and top.clock_hz == 100_000_000
    plan = platform.build(top, name=NAME, do_build=False)
    lpf = plan.files[f"{NAME}.lpf"]
    # Sixteen pins a sensor, the UART's tx, eight LEDs, the oscillator and the FIRE 1 button.
    assert lpf.count('LOCATE COMP "ov7670_') == 48
    assert 'LOCATE COMP "camera_' not in lpf
    rtlil = plan.files[f"{NAME}.il"]
    # The PLL: 25 MHz in, the VCO at 25 · 4 · 6 = 600 MHz, 600 / 6 = 100 MHz, 600 / 24 = 25 MHz.
    assert rtlil.count("cell \\EHXPLLL") == 1
    for parameter in ("CLKI_DIV 1", "CLKFB_DIV 4", "CLKOP_DIV 6", "CLKOS_DIV 24"):
        assert f"parameter \\{parameter}\n" in rtlil, parameter
    assert 'attribute \\FREQUENCY_PIN_CLKOP "100"' in rtlil
    for name in ("siod", "sioc", "xclk", "reset", "pwdn"):
        assert f'"ov7670_0__{name}' in lpf, name


def test_ov7670_build_errors_are_one_line():
    assert_one_line_error(trinocular("build", "--camera", "ov7670"),
                          "--camera ov7670 takes the sensors: use it with --source cameras")
    assert_one_line_error(trinocular("build", "--camera", "usb"), "invalid choice")


def test_a_board_takes_test_images_or_sensors():
    with pytest.raises(TypeError, match="Sensors must be an OV7670Setup, not {}"):
        BoardTop(BOARD, sensors={})
    with pytest.raises(TypeError, match="A board takes test images or sensors, not both"):
        BoardTop(BOARD, test_images=stored_triplet(BOARD, DISTANCE_M),
                 sensors=OV7670Setup(clock_hz=1e6))
