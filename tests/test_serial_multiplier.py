"""SerialMultiplier: unsigned a × signed b by shift and add, in the Amaranth simulator."""

import itertools

import numpy as np
import pytest
from amaranth.hdl import signed, unsigned
from amaranth.lib import wiring

from trinocular.hdl.tracker import FPS_BITS, RATE_BITS, SerialMultiplier
from trinocular.sim.gateware.stimulus import simulate

from helpers import start_operation


def extremes(a_width, b_width):
    """Operand pairs at the corners of both ranges, and 0."""
    a_values = [0, 1, (1 << a_width) - 1, 1 << (a_width - 1)]
    b_values = [0, 1, -1, -(1 << (b_width - 1)), (1 << (b_width - 1)) - 1]
    return list(itertools.product(a_values, b_values))


def random_pairs(a_width, b_width, count, seed):
    rng = np.random.default_rng(seed)
    return [(int(rng.integers(0, 1 << a_width)),
             int(rng.integers(-(1 << (b_width - 1)), 1 << (b_width - 1))))
            for _ in range(count)]


def noise(rng, dut):
    """Random operands on the inputs (which must not matter once ``start`` is low)."""
    a_width, b_width = len(dut.a), len(dut.b)
    return (int(rng.integers(0, 1 << a_width)),
            int(rng.integers(-(1 << (b_width - 1)), 1 << (b_width - 1))))


async def wait_done(ctx, dut, rng):
    """Count the cycles ``busy`` is high from now, scrambling the operand inputs meanwhile."""
    busy = 0
    while ctx.get(dut.busy):
        busy += 1
        assert busy <= dut.cycles + 2, "busy does not fall"
        a, b = noise(rng, dut)
        ctx.set(dut.a, a)
        ctx.set(dut.b, b)
        await ctx.tick()
    return busy


def run_products(a_width, b_width, pairs, idle=0, seed=0):
    """Multiply ``pairs`` one after another (``idle`` cycles between); returns, per pair, the
    busy cycles and the product when busy fell, and every product seen while idle after it."""
    dut = SerialMultiplier(a_width, b_width)
    rng = np.random.default_rng(seed)
    results = []

    async def testbench(ctx):
        assert not ctx.get(dut.busy) and ctx.get(dut.product) == 0     # after reset
        for a, b in pairs:
            await start_operation(ctx, dut, a, b)
            busy = await wait_done(ctx, dut, rng)
            product = ctx.get(dut.product)
            held = []
            for _ in range(idle):
                x, y = noise(rng, dut)
                ctx.set(dut.a, x)
                ctx.set(dut.b, y)
                await ctx.tick()
                held.append((ctx.get(dut.busy), ctx.get(dut.product)))
            results.append((busy, product, held))

    simulate(dut, testbench)
    return results


def check(a_width, b_width, pairs, idle=0, seed=0):
    results = run_products(a_width, b_width, pairs, idle, seed)
    assert len(results) == len(pairs)
    for (a, b), (busy, product, held) in zip(pairs, results):
        assert busy == a_width, (a, b)
        assert product == a * b, (a, b)
        assert held == [(0, a * b)] * idle, (a, b)


def test_ports_and_cycles():
    dut = SerialMultiplier(5, 7)
    assert dut.cycles == 5
    assert isinstance(dut, wiring.Component)
    assert dut.a.shape() == unsigned(5) and dut.b.shape() == signed(7)
    assert dut.product.shape() == signed(12)
    assert len(dut.start) == 1 and len(dut.busy) == 1


@pytest.mark.parametrize("a_width, b_width", [(1, 1), (1, 4), (4, 1), (3, 3), (2, 5)])
def test_every_product_of_small_operands(a_width, b_width):
    pairs = list(itertools.product(range(1 << a_width),
                                   range(-(1 << (b_width - 1)), 1 << (b_width - 1))))
    check(a_width, b_width, pairs)


@pytest.mark.parametrize("a_width, b_width", [(FPS_BITS, RATE_BITS), (17, 26), (6, 12)])
def test_extreme_and_random_operands(a_width, b_width):
    # The tracker's widths: v·Δ and v·FPS_Q8 (16 × 24), α·e and β·e (17-bit gains × 26).
    pairs = extremes(a_width, b_width) + random_pairs(a_width, b_width, 40, seed=a_width)
    check(a_width, b_width, pairs)
    # The corners reach the ends of the product's range.
    products = [a * b for a, b in pairs]
    assert min(products) == -((1 << a_width) - 1) * (1 << (b_width - 1))
    assert max(products) == ((1 << a_width) - 1) * ((1 << (b_width - 1)) - 1)


def test_product_is_held_until_the_next_start():
    check(8, 10, extremes(8, 10) + random_pairs(8, 10, 10, seed=5), idle=5, seed=2)


def restart_run(a_width, b_width, first, second, after):
    """Start ``first``, then ``second`` in the ``after``-th busy cycle (0: the one right after
    the start). Returns the busy cycles seen after the second start and the product then."""
    dut = SerialMultiplier(a_width, b_width)
    rng = np.random.default_rng(after)
    out = []

    async def testbench(ctx):
        await start_operation(ctx, dut, *first)
        for _ in range(after):
            assert ctx.get(dut.busy)
            await ctx.tick()
        assert ctx.get(dut.busy)
        await start_operation(ctx, dut, *second)
        busy = await wait_done(ctx, dut, rng)
        out.append((busy, ctx.get(dut.product)))

    simulate(dut, testbench)
    return out[0]


@pytest.mark.parametrize("after", range(6))
def test_a_start_while_busy_restarts_with_the_new_operands(after):
    first, second = (63, -512), (45, 301)
    busy, product = restart_run(6, 10, first, second, after)
    assert busy == 6                       # a whole multiplication from the second start
    assert product == 45 * 301


def test_start_held_high_takes_the_last_operands():
    dut = SerialMultiplier(6, 8)
    seen = []

    async def testbench(ctx):
        ctx.set(dut.start, 1)
        for a, b in [(63, -128), (17, 99), (40, -3)]:
            ctx.set(dut.a, a)
            ctx.set(dut.b, b)
            await ctx.tick()
            seen.append(ctx.get(dut.busy))
        ctx.set(dut.start, 0)
        busy = await wait_done(ctx, dut, np.random.default_rng(0))
        seen.append((busy, ctx.get(dut.product)))

    simulate(dut, testbench)
    assert seen == [1, 1, 1, (6, 40 * -3)]
