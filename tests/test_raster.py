"""Raster stream helpers: check_size, the layouts and signature, and RasterTracker in simulation."""

import numpy as np
import pytest
from amaranth.hdl import signed
from amaranth.lib import data, stream

from trinocular.hdl.raster import (
    EDGE_LAYOUT,
    RasterTracker,
    check_size,
    input_layout,
    output_layout,
    raster_signature,
)
from trinocular.sim.gateware.stimulus import gap_pattern, simulate

# --- check_size ------------------------------------------------------------------------------


def test_check_size_accepts_the_minimum_and_more():
    assert check_size(5, 3, min_width=5, min_height=3) is None
    assert check_size(256, 256, min_width=5, min_height=3) is None


@pytest.mark.parametrize("width, shown", [
    (4, "4"), (0, "0"), (-7, "-7"), (True, "True"), (False, "False"), (5.0, "5.0"),
    ("8", "'8'"), (None, "None"), (np.int64(8), r"np\.int64\(8\)"),
])
def test_check_size_rejects_a_bad_width(width, shown):
    with pytest.raises(TypeError,
                       match=rf"^Frame width must be an integer of at least 5, not {shown}$"):
        check_size(width, 3, min_width=5, min_height=3)


@pytest.mark.parametrize("height, shown", [
    (2, "2"), (True, "True"), (3.5, "3.5"), ("3", "'3'"), (None, "None"),
])
def test_check_size_rejects_a_bad_height(height, shown):
    with pytest.raises(TypeError,
                       match=rf"^Frame height must be an integer of at least 3, not {shown}$"):
        check_size(5, height, min_width=5, min_height=3)


def test_check_size_rejects_bools_even_where_their_value_would_do():
    # True == 1 passes `>= 1`, but a bool is not a frame size.
    with pytest.raises(TypeError, match=r"^Frame width .* not True$"):
        check_size(True, 1, min_width=1, min_height=1)
    with pytest.raises(TypeError, match=r"^Frame height .* not True$"):
        check_size(1, True, min_width=1, min_height=1)


def test_check_size_reports_the_width_first():
    with pytest.raises(TypeError, match=r"^Frame width must be an integer of at least 8, not 1$"):
        check_size(1, 1, min_width=8, min_height=8)


# --- layouts and signature -------------------------------------------------------------------


def _fields(layout):
    return [(name, field.shape, field.offset) for name, field in layout]


def test_edge_layout_has_one_bit_per_polarity():
    assert _fields(EDGE_LAYOUT) == [("pos", 1, 0), ("neg", 1, 1)]
    assert EDGE_LAYOUT.size == 2


def test_input_layout_is_data_then_first():
    layout = input_layout(signed(7))
    assert isinstance(layout, data.StructLayout)
    assert _fields(layout) == [("data", signed(7), 0), ("first", 1, 7)]
    assert layout.size == 8
    edges = input_layout(EDGE_LAYOUT)
    assert _fields(edges) == [("data", EDGE_LAYOUT, 0), ("first", 1, 2)]


def test_output_layout_adds_inside():
    layout = output_layout(signed(7))
    assert isinstance(layout, data.StructLayout)
    assert _fields(layout) == [("data", signed(7), 0), ("first", 1, 7), ("inside", 1, 8)]
    assert output_layout(EDGE_LAYOUT).size == 4


def test_raster_signature_is_always_ready():
    layout = output_layout(EDGE_LAYOUT)
    sig = raster_signature(layout)
    assert isinstance(sig, stream.Signature)
    assert sig.always_ready and not sig.always_valid
    assert sig == stream.Signature(layout, always_ready=True)
    assert sig != stream.Signature(layout)
    port = sig.create()
    assert port.p.shape() == layout
    # An always-ready stream's ready is the constant 1: cameras cannot be held off.
    assert port.ready.value == 1 and len(port.ready) == 1


# --- RasterTracker ---------------------------------------------------------------------------


def schedule_of(elements, gaps, seed):
    """Per-cycle ``(step, first)``: ``gaps[k]`` idle cycles before element ``k`` (its ``first``
    flag ``elements[k]``). Idle cycles carry a random ``first``, which must be ignored."""
    rng = np.random.default_rng(seed)
    cycles = []
    for k, first in enumerate(elements):
        cycles += [(0, int(rng.integers(2))) for _ in range(int(gaps[k]))]
        cycles.append((1, int(first)))
    return cycles + [(0, 1), (0, 0)]


def reference(width, height, latency, schedule):
    """What the docstring promises on each cycle: the pixel ``latency`` elements behind the
    next input, ``(x, y)``, or None where that element belongs to no frame (before the first
    ``first``, or at or after its ``width · height``-th element)."""
    firsts, n, out = [], 0, []
    for step, first in schedule:
        k = n - latency
        begun = [f for f in firsts if f <= k]
        if k < 0 or not begun or k - begun[-1] >= width * height:
            out.append(None)
        else:
            p = k - begun[-1]
            out.append((p % width, p // width))
        if step:
            if first:
                firsts.append(n)
            n += 1
    return out


def run(width, height, latency, schedule):
    """Per cycle, ``(x, y, inside, at_first)`` as the tracker shows them during that cycle."""
    dut = RasterTracker(width, height, latency)
    seen = []

    async def testbench(ctx):
        for step, first in schedule:
            ctx.set(dut.step, step)
            ctx.set(dut.first, first)
            seen.append((ctx.get(dut.x), ctx.get(dut.y), ctx.get(dut.inside),
                         ctx.get(dut.at_first)))
            await ctx.tick()

    simulate(dut, testbench)
    return seen


def frames_for(width, height, latency):
    """A stream: a lead-in, a frame, filler, two frames back to back, a truncated frame where
    the contract allows one (a new ``first`` ``latency`` elements in), a last frame, and a long
    run-out. Returns the ``first`` flags and the pixels each frame should show."""
    pixels = width * height
    plan = [(pixels, 4), (pixels, 0), (pixels, 0)]
    if latency < pixels:
        plan.append((latency, 0))         # cut short by the next frame's first
    plan.append((pixels, 0))
    elements, lengths = [0] * 3, []
    for length, filler in plan:
        elements += [1] + [0] * (length - 1)
        # A new first must come at least `latency` elements after the one before.
        elements += [0] * max(filler, latency - length)
        lengths.append(length)
    elements += [0] * (latency + 2 * pixels + 2)
    return elements, lengths


SHAPES = [(5, 3), (1, 4), (4, 1), (2, 2)]


@pytest.mark.parametrize("width, height", SHAPES)
@pytest.mark.parametrize("latency", [1, 2, 7, 15, 20])
@pytest.mark.parametrize("probability", [0.0, 0.4])
def test_tracker_follows_the_input_latency_elements_behind(width, height, latency, probability):
    elements, lengths = frames_for(width, height, latency)
    gaps = gap_pattern(len(elements), probability, seed=latency + 31 * width + height)
    schedule = schedule_of(elements, gaps, seed=latency)
    seen = run(width, height, latency, schedule)
    expected = reference(width, height, latency, schedule)

    for cycle, ((x, y, inside, at_first), want) in enumerate(zip(seen, expected)):
        assert inside == (want is not None), f"cycle {cycle}"
        if want is not None:
            assert (x, y) == want, f"cycle {cycle}"
        assert at_first == (want == (0, 0)), f"cycle {cycle}"

    # Independently of the reference: on the steps (where a unit emits an output), each frame's
    # pixels appear once each, in raster order, starting at at_first.
    raster_order = [(p % width, p // width) for p in range(width * height)]
    groups = []
    for (step, _), (x, y, inside, at_first) in zip(schedule, seen):
        if step and inside:
            if at_first:
                groups.append([])
            groups[-1].append((x, y))
    assert [len(g) for g in groups] == lengths
    assert all(g == raster_order[:len(g)] for g in groups)


@pytest.mark.parametrize("latency", [1, 7])
def test_first_output_pixel_comes_latency_elements_after_first(latency):
    # Continuous input: the step that transfers element `latency` emits pixel (0, 0).
    elements = [1] + [0] * 30
    schedule = [(1, f) for f in elements]
    seen = run(5, 3, latency, schedule)
    insides = [inside for _, _, inside, _ in seen]
    assert insides[:latency + 1] == [0] * latency + [1]
    assert seen[latency] == (0, 0, 1, 1)
    assert seen[latency + 1] == (1, 0, 1, 0)
    assert seen[latency + 5] == (0, 1, 1, 0)
    assert insides[latency:latency + 15] == [1] * 15
    assert insides[latency + 15] == 0                          # the frame is over


def test_gaps_hold_the_position():
    # The same element with and without idle cycles between: idle cycles change nothing.
    schedule = [(1, 1), (1, 0), (1, 0), (0, 1), (0, 0), (0, 1), (1, 0), (1, 0)]
    seen = run(5, 3, 2, schedule)
    assert seen[2] == (0, 0, 1, 1)
    assert seen[3] == (1, 0, 1, 0)
    assert seen[3] == seen[4] == seen[5] == seen[6]           # held over the gap
    assert seen[7] == (2, 0, 1, 0)


def test_no_frame_no_inside():
    # Without a first the position counter runs (and wraps through (0, 0)), but never inside.
    schedule = [(1, 0)] * (2 * 15 + 5) + [(0, 1)] * 10
    for latency in (1, 4):
        seen = run(5, 3, latency, schedule)
        assert not any(inside or at_first for _, _, inside, at_first in seen)


def test_latency_must_be_at_least_one():
    with pytest.raises(AssertionError):
        RasterTracker(5, 3, 0)
