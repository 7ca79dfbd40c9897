"""An 8N1 UART transmitter for the board top's result lines."""

from amaranth.hdl import Cat, Module, Signal
from amaranth.lib import stream, wiring
from amaranth.lib.wiring import In, Out

__all__ = ["UARTTransmitter"]


class UARTTransmitter(wiring.Component):
    """Bytes in, an asynchronous serial line out: one start bit (0), eight data bits LSB first,
    one stop bit (1), each ``divisor`` clock cycles long; the line idles high.

    Parameters
    ----------
    divisor : int
        Clock cycles per bit (for example 217 for 115 200 baud at 25 MHz), at least 2.

    Members
    -------
    i : In(stream of 8-bit bytes)
        Taken when the transmitter is idle or ending a stop bit; a byte takes
        ``10 · divisor`` cycles, so the throughput is one byte per ``10 · divisor`` cycles.
    tx : Out(1)
        The serial line.

    Raises
    ------
    TypeError
        ``divisor`` is not an integer of at least 2.
    """

    def __init__(self, divisor):
        if isinstance(divisor, bool) or not isinstance(divisor, int) or divisor < 2:
            raise TypeError(f"Divisor must be an integer of at least 2, not {divisor!r}")
        self._divisor = divisor
        super().__init__({"i": In(stream.Signature(8)), "tx": Out(1)})

    @property
    def divisor(self):
        return self._divisor

    def elaborate(self, platform):
        m = Module()
        shift = Signal(10, init=0x3FF)     # the frame, sent from bit 0: start, data, stop
        bits = Signal(range(11))           # bits still to send
        timer = Signal(range(self._divisor))
        # Ready in the stop bit's last cycle too, so that bytes follow back to back.
        m.d.comb += [self.i.ready.eq((bits == 0) | ((bits == 1) & (timer == 0))),
                     self.tx.eq(shift[0])]
        with m.If(self.i.valid & self.i.ready):
            m.d.sync += [shift.eq(Cat(0, self.i.payload, 1)), bits.eq(10),
                         timer.eq(self._divisor - 1)]
        with m.Elif(bits != 0):
            with m.If(timer == 0):
                m.d.sync += [shift.eq(Cat(shift[1:], 1)), bits.eq(bits - 1),
                             timer.eq(self._divisor - 1)]
            with m.Else():
                m.d.sync += timer.eq(timer - 1)
        return m
