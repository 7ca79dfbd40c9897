"""UARTTransmitter: 8N1 frames, bit time, back-to-back bytes."""

import itertools

import pytest

from trinocular.hdl.uart import UARTTransmitter
from trinocular.sim.gateware.board import decode_uart
from trinocular.sim.gateware.stimulus import simulate


@pytest.mark.parametrize("divisor", [2, 5, 8])
def test_sends_every_byte_as_8n1(divisor):
    dut = UARTTransmitter(divisor)
    message = bytes([0x00, 0xFF, 0x55, 0xA3]) + b"ok\n"
    received = []

    async def sender(ctx):
        for byte in message:
            ctx.set(dut.i.payload, byte)
            ctx.set(dut.i.valid, 1)
            await ctx.tick().until(dut.i.ready)
        ctx.set(dut.i.valid, 0)

    async def receiver(ctx):
        await decode_uart(ctx, dut.tx, divisor, received, lines=1)

    cycles = []

    async def counter(ctx):
        n = 0
        while len(received) < len(message):
            await ctx.tick()
            n += 1
        cycles.append(n)

    simulate(dut, sender, receiver, counter)
    assert "".join(received).encode("latin-1") == message
    # Back to back: ten bit times a byte (the last stop bit is still being sent).
    assert 10 * divisor * (len(message) - 1) < cycles[0] <= 10 * divisor * len(message)


def test_line_idles_high():
    dut = UARTTransmitter(4)
    seen = []

    async def watch(ctx):
        for _ in range(50):
            seen.append(ctx.get(dut.tx))
            await ctx.tick()

    simulate(dut, watch)
    assert set(seen) == {1}


def test_divisor_is_checked():
    with pytest.raises(TypeError, match=r"^Divisor must be an integer of at least 2, not 1$"):
        UARTTransmitter(1)
    with pytest.raises(TypeError, match=r"not 'fast'$"):
        UARTTransmitter("fast")


@pytest.mark.parametrize("divisor", [2, 5, 8])
def test_every_bit_lasts_divisor_cycles(divisor):
    # 0x55 alternates from the start bit to the stop bit: every bit is one run of the line.
    dut = UARTTransmitter(divisor)
    line = []
    ready = []

    async def testbench(ctx):
        ctx.set(dut.i.payload, 0x55)
        ctx.set(dut.i.valid, 1)
        await ctx.tick().until(dut.i.ready)
        ctx.set(dut.i.valid, 0)
        for _ in range(12 * divisor):
            line.append(ctx.get(dut.tx))
            ready.append(ctx.get(dut.i.ready))
            await ctx.tick()

    simulate(dut, testbench)
    runs = [len(list(group)) for _, group in itertools.groupby(line)]
    # start 0, bits 1 0 1 0 1 0 1 0, then the stop bit and the idle line (one run of 1s).
    assert runs[:9] == [divisor] * 9
    assert runs[9] >= divisor and len(runs) == 10
    # The next byte may start in the stop bit's last cycle: the stop bit is whole.
    assert ready.index(1) == 10 * divisor - 1
