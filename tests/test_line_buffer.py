"""LineBuffer: the rows above the current column, from one memory."""

import numpy as np
import pytest

from trinocular.hdl.line_buffer import LineBuffer
from trinocular.sim.gateware.stimulus import simulate


@pytest.mark.parametrize("length, lines, width", [(5, 1, 8), (7, 2, 8), (4, 4, 2)])
def test_outputs_are_the_values_whole_lines_ago(length, lines, width):
    dut = LineBuffer(width, length, lines)
    rng = np.random.default_rng(length)
    count = length * (lines + 3)
    values = rng.integers(0, 1 << width, count).tolist()
    enables = rng.random(3 * count) < 0.6           # advance on a random 60 % of cycles
    seen = []

    async def testbench(ctx):
        sent = 0
        for en in enables:
            if sent == count:
                break
            ctx.set(dut.en, int(en))
            ctx.set(dut.i, values[sent])
            if en:
                # Combinational read: the rows above the column being written, this cycle.
                seen.append([ctx.get(dut.o[k]) for k in range(lines)])
                sent += 1
            await ctx.tick()

    simulate(dut, testbench)
    assert len(seen) == count
    for n, rows in enumerate(seen):
        expected = [values[n - (k + 1) * length] if n >= (k + 1) * length else 0
                    for k in range(lines)]
        assert rows == expected, f"element {n}"


def test_memory_bits():
    assert LineBuffer(8, 256, 2).memory_bits == 4096


def test_length_must_be_at_least_two():
    with pytest.raises(TypeError, match=r"^Line length must be an integer of at least 2, not 1$"):
        LineBuffer(8, 1)


def test_length_must_be_an_integer():
    with pytest.raises(TypeError, match=r"^Line length must be an integer of at least 2, not 'x'$"):
        LineBuffer(8, "x")


def test_lines_must_be_positive():
    with pytest.raises(TypeError, match=r"^Number of lines must be a positive integer, not 0$"):
        LineBuffer(8, 16, 0)


def test_shape_must_be_a_shape():
    with pytest.raises(TypeError):
        LineBuffer("wide", 16)
