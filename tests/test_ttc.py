"""The time to collision after the gap tracker: the serial divider against Python's integer
division, and TimeToCollision against its rule (`trinocular.sim.analysis.track`'s
time_to_collision_ds and ttc_warning), in the Amaranth simulator."""

import itertools

import numpy as np
import pytest

from trinocular.hdl.tracker import SPEED_BITS, TrackerParams
from trinocular.hdl.ttc import (
    TTC_DIVIDEND_BITS,
    TTC_MAX_DS,
    SerialDivider,
    TimeToCollision,
    min_closing_cms,
    warning_threshold_ds,
)
from trinocular.sim.analysis.track import time_to_collision_ds, ttc_warning
from trinocular.sim.gateware.stimulus import TRACKER_FIELDS, simulate

from helpers import start_operation

# --- the divider ------------------------------------------------------------------------------



def divide(a_width, b_width, pairs, idle=2, seed=0):
    """Divide ``pairs`` one after another (``idle`` cycles between, the operand inputs
    scrambled while busy and idle); per pair: busy cycles, quotient, remainder, and whether
    both were held while idle."""
    dut = SerialDivider(a_width, b_width)
    rng = np.random.default_rng(seed)
    out = []

    def scramble(ctx):
        ctx.set(dut.a, int(rng.integers(0, 1 << a_width)))
        ctx.set(dut.b, int(rng.integers(0, 1 << b_width)))

    async def testbench(ctx):
        assert not ctx.get(dut.busy)
        for a, b in pairs:
            await start_operation(ctx, dut, a, b)
            busy = 0
            while ctx.get(dut.busy):
                busy += 1
                assert busy <= dut.cycles + 2, "busy does not fall"
                scramble(ctx)
                await ctx.tick()
            result = (ctx.get(dut.quotient), ctx.get(dut.remainder))
            held = True
            for _ in range(idle):
                scramble(ctx)
                await ctx.tick()
                held &= (ctx.get(dut.quotient), ctx.get(dut.remainder)) == result
            out.append((busy, *result, held))

    simulate(dut, testbench)
    return out


def check_division(a_width, b_width, pairs, **kwargs):
    results = divide(a_width, b_width, pairs, **kwargs)
    assert len(results) == len(pairs)
    for (a, b), (busy, quotient, remainder, held) in zip(pairs, results):
        assert busy == a_width, (a, b)
        if b == 0:                          # the restoring algorithm's answer
            assert (quotient, remainder) == ((1 << a_width) - 1, a % (1 << b_width)), (a, b)
        else:
            assert (quotient, remainder) == (a // b, a % b), (a, b)
        assert held, (a, b)


@pytest.mark.parametrize("a_width, b_width", [(1, 1), (3, 2), (4, 4), (2, 5), (5, 3)])
def test_every_quotient_of_small_operands(a_width, b_width):
    check_division(a_width, b_width,
                   list(itertools.product(range(1 << a_width), range(1 << b_width))), idle=0)


def test_extreme_and_random_operands_at_the_ttc_widths():
    # 10 · gap_cm (20 bits) over a positive closing speed (15 bits), and the corners.
    a_width, b_width = TTC_DIVIDEND_BITS, SPEED_BITS - 1
    corners = list(itertools.product([0, 1, 10 * 65535, (1 << a_width) - 1, 1 << (a_width - 1)],
                                     [0, 1, 51, (1 << b_width) - 1, 1 << (b_width - 1)]))
    rng = np.random.default_rng(4)
    randoms = [(int(rng.integers(0, 1 << a_width)), int(rng.integers(1, 1 << b_width)))
               for _ in range(30)]
    check_division(a_width, b_width, corners + randoms, seed=1)


def test_a_start_while_busy_begins_again():
    dut = SerialDivider(8, 4)
    seen = []

    async def testbench(ctx):
        for a, b, cycles in [(255, 3, 3), (200, 7, None)]:
            await start_operation(ctx, dut, a, b)
            busy = 0
            while ctx.get(dut.busy) and busy != cycles:
                busy += 1
                await ctx.tick()
            seen.append((busy, ctx.get(dut.quotient), ctx.get(dut.remainder)))

    simulate(dut, testbench)
    assert seen[1] == (8, 200 // 7, 200 % 7)


# --- the time to collision --------------------------------------------------------------------


def track(gap_cm, speed_cms, speed_valid=1, track=1, age=0):
    return {"track": track, "speed_valid": speed_valid, "gap_cm": gap_cm,
            "closing_speed_cms": speed_cms, "age": age}


#: The fields of :func:`~trinocular.hdl.ttc.ttc_layout`.
TTC_FIELDS = (*TRACKER_FIELDS, "ttc_valid", "ttc_ds", "warning")


def run_ttc(tracks, params=TrackerParams(), warning_s=2.0, gap=30):
    """Each track into a TimeToCollision, ``gap`` cycles apart; per track: the cycles to the
    output, its payload, and whether the payload was held until the next input."""
    dut = TimeToCollision(params, warning_s)
    out = []

    async def producer(ctx):
        for item in tracks:
            for name, value in item.items():
                ctx.set(getattr(dut.i.payload, name), value)
            ctx.set(dut.i.valid, 1)
            await ctx.tick()
            ctx.set(dut.i.valid, 0)
            for name in TRACKER_FIELDS:        # the tracker's outputs change after it: unused
                ctx.set(getattr(dut.i.payload, name), 0)
            await ctx.tick().repeat(gap - 1)

    async def consumer(ctx):
        cycle, sent = 0, []
        async for _, _, i_valid, valid, payload in ctx.tick().sample(
                dut.i.valid, dut.o.valid, dut.o.payload):
            if i_valid:
                sent.append(cycle)
            fields = {name: int(getattr(payload, name)) for name in TTC_FIELDS}
            if valid:
                out.append([cycle - sent[len(out)], fields, True])
            elif out:                          # held until the next output
                out[-1][2] &= out[-1][1] == fields
            cycle += 1

    async def finisher(ctx):
        await ctx.tick().repeat(gap * len(tracks) + dut.latency + 2)

    simulate(dut, producer, finisher, background=[consumer])
    return dut, out


def expected_ttc(item, params, warning_s):
    ttc = time_to_collision_ds(item, params)
    return {**item, "ttc_valid": int(ttc is not None), "ttc_ds": ttc or 0,
            "warning": int(ttc_warning(ttc, warning_s))}


def check_ttc(tracks, params=TrackerParams(), warning_s=2.0):
    dut, out = run_ttc(tracks, params, warning_s)
    assert len(out) == len(tracks)
    for item, (latency, got, held) in zip(tracks, out):
        assert latency == dut.latency == TTC_DIVIDEND_BITS + 2
        assert got == expected_ttc(item, params, warning_s), item
        assert held, item
    return out


def test_edge_cases_of_the_rule():
    threshold = warning_threshold_ds(2.0)
    tracks = [
        track(1000, 0),                    # no closing speed: no TTC
        track(1000, -500),                 # opening: none
        track(1000, 50),                   # at min_closing_mps exactly: none
        track(10000, 51),                  # just above: 196.0 s, saturated to 99.9
        track(1000, 5000, speed_valid=0),  # a young track: none
        track(0, 0, 0, track=0),           # no track
        track(0, 700),                     # at the vehicle: 0.0 s
        track(65535, 32767),               # the largest gap and speed: 20.0 s
        track(1400, 700),                  # exactly the threshold (2.0 s): no warning
        track(1399, 700),                  # just under: 1.9 s, a warning
        track(65535, 51),                  # the largest quotient, saturated
        track(999, 10),                    # below min_closing, would be 99.9
        track(2000, -32768),               # the most negative speed
    ]
    out = check_ttc(tracks)
    ttcs = [(got["ttc_valid"], got["ttc_ds"], got["warning"]) for _, got, _ in out]
    assert ttcs == [(0, 0, 0), (0, 0, 0), (0, 0, 0), (1, TTC_MAX_DS, 0), (0, 0, 0), (0, 0, 0),
                    (1, 0, 1), (1, 20, 0), (1, threshold, 0), (1, threshold - 1, 1),
                    (1, TTC_MAX_DS, 0), (0, 0, 0), (0, 0, 0)]


def test_random_tracks_and_another_threshold():
    rng = np.random.default_rng(7)
    tracks = [track(int(rng.integers(0, 1 << 16)), int(rng.integers(-2000, 6000)),
                    speed_valid=int(rng.random() < 0.9)) for _ in range(40)]
    params = TrackerParams(min_closing_mps=0.57)
    out = check_ttc(tracks, params, warning_s=12.5)
    assert min_closing_cms(params) == 57
    assert {got["warning"] for _, got, _ in out} == {0, 1}
    assert any(got["ttc_valid"] and not got["warning"] for _, got, _ in out)


@pytest.mark.parametrize("seconds, tenths", [(0, 0), (2.0, 20), (0.26, 3), (1.04, 10),
                                             (100, 1000)])
def test_warning_threshold_in_tenths(seconds, tenths):
    assert warning_threshold_ds(seconds) == tenths


@pytest.mark.parametrize("bad", [-0.1, 100.1, float("nan"), "2", True])
def test_warning_threshold_must_be_seconds_within_range(bad):
    with pytest.raises(ValueError, match=r"^the time-to-collision warning must be a number of "
                                         r"seconds within 0 … 100, not "):
        TimeToCollision(warning_s=bad)
