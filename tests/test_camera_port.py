"""CameraPort: a parallel camera's pixel clock, frame/line valid and data as a raster stream."""

import numpy as np
import pytest

from trinocular.hdl.camera_port import MIN_PIXEL_DIVISOR, CameraPort
from trinocular.sim.gateware.stimulus import simulate


def camera_waveform(frames, rng, *, h_blank=3, v_blank=2, slowest=7, lead=0):
    """Per system cycle, the pins ``(pclk, fv, lv, data)`` of a camera sending ``frames``.

    Each pixel clock lasts a random 4 … ``slowest`` cycles (an uneven clock, but never faster
    than a quarter of the system clock); data, fv and lv change when pclk falls. ``lead``
    pixel clocks of fv high and lv low come before each frame's first line.
    """
    pixels = []        # (fv, lv, data) per pixel clock
    for frame in frames:
        height, width = frame.shape
        pixels += [(0, 0, 0)] * v_blank + [(1, 0, 0)] * lead
        for y in range(height):
            pixels += [(1, 1, int(v)) for v in frame[y]] + [(1, 0, 0)] * h_blank
        pixels += [(0, 0, 0)] * v_blank
    cycles = []
    for fv, lv, data in pixels:
        period = int(rng.integers(MIN_PIXEL_DIVISOR, slowest + 1))
        low = period // 2
        cycles += [(0, fv, lv, data)] * low + [(1, fv, lv, data)] * (period - low)
    return cycles + [(0, 0, 0, 0)] * 8


def run(waveform):
    """The pixels ``(data, first)`` a CameraPort makes of ``waveform``."""
    dut = CameraPort()
    out = []

    async def testbench(ctx):
        for pclk, fv, lv, data in waveform:
            ctx.set(dut.pins.pclk, pclk)
            ctx.set(dut.pins.fv, fv)
            ctx.set(dut.pins.lv, lv)
            ctx.set(dut.pins.data, data)
            await ctx.tick()
            if ctx.get(dut.o.valid):
                out.append((ctx.get(dut.o.payload.data), ctx.get(dut.o.payload.first)))

    simulate(dut, testbench)
    return out


def test_frames_arrive_in_raster_order_with_first_marked():
    rng = np.random.default_rng(1)
    frames = [rng.integers(0, 256, (5, 7), dtype=np.uint8) for _ in range(3)]
    out = run(camera_waveform(frames, rng))
    assert [d for d, _ in out] == [int(v) for f in frames for v in f.reshape(-1)]
    firsts = [k for k, (_, first) in enumerate(out) if first]
    assert firsts == [0, 35, 70]


def test_nothing_leaves_outside_frame_and_line_valid():
    rng = np.random.default_rng(2)
    waveform = [(pclk, 0, lv, 0xAA) for pclk, _, lv, _ in camera_waveform(
        [np.zeros((3, 4), np.uint8)], rng)]                       # fv never high
    waveform += [(pclk, fv, 0, 0x55) for pclk, fv, _, _ in camera_waveform(
        [np.zeros((3, 4), np.uint8)], rng)]                       # lv never high
    assert run(waveform) == []


@pytest.mark.parametrize("h_blank", [1, 6])
def test_first_pixel_right_after_frame_valid_rises(h_blank):
    # fv and lv rise on the same pixel clock: that pixel is the frame's first.
    rng = np.random.default_rng(3)
    frame = np.arange(12, dtype=np.uint8).reshape(3, 4)
    out = run(camera_waveform([frame, frame], rng, h_blank=h_blank, v_blank=1))
    assert [d for d, _ in out] == list(range(12)) * 2
    assert [k for k, (_, first) in enumerate(out) if first] == [0, 12]


def test_latency_from_the_pixel_clock_edge():
    dut = CameraPort()
    seen = []

    async def testbench(ctx):
        ctx.set(dut.pins.fv, 1)
        ctx.set(dut.pins.lv, 1)
        ctx.set(dut.pins.data, 0x3C)
        await ctx.tick().repeat(4)
        ctx.set(dut.pins.pclk, 1)          # the edge, in this cycle
        for cycle in range(8):
            await ctx.tick()
            if ctx.get(dut.o.valid):
                seen.append((cycle + 1, ctx.get(dut.o.payload.data)))

    simulate(dut, testbench)
    assert seen == [(dut.latency, 0x3C)]


def test_frame_valid_before_line_valid():
    # The usual sensor timing: fv rises some pixel clocks before the first line's lv.
    rng = np.random.default_rng(4)
    frames = [rng.integers(0, 256, (3, 5), dtype=np.uint8) for _ in range(2)]
    out = run(camera_waveform(frames, rng, lead=4))
    assert [d for d, _ in out] == [int(v) for f in frames for v in f.reshape(-1)]
    assert [k for k, (_, first) in enumerate(out) if first] == [0, 15]


def test_a_frame_under_way_at_reset_is_not_a_new_one():
    # The port starts in the middle of a frame (fv already high, lines coming): those pixels
    # pass without `first`; the next frame, after fv has been low, is the first one.
    rng = np.random.default_rng(5)
    frame = np.arange(20, dtype=np.uint8).reshape(4, 5)
    whole = camera_waveform([frame, frame], rng, v_blank=2)
    pclk_high = [k for k, (pclk, fv, lv, _) in enumerate(whole) if pclk and lv]
    start = pclk_high[7 * MIN_PIXEL_DIVISOR] - 1        # a few pixels into the first frame
    out = run(whole[start:])
    firsts = [k for k, (_, first) in enumerate(out) if first]
    assert len(firsts) == 1
    assert [d for d, _ in out[firsts[0]:]] == list(range(20))
    assert 0 < firsts[0] < 20                            # the partial frame came before it
