"""Spatial gradient: two column sums address the 16K × 7 Sobel-Ratio PROM (§4.2, figure 3)."""

import numpy as np
from amaranth.hdl import Cat, Module, Mux, Signal, signed
from amaranth.lib import memory, wiring
from amaranth.lib.wiring import In, Out

from .line_buffer import LineBuffer
from .raster import RasterTracker, check_size, input_layout, output_layout, raster_signature
from .tables import GRADIENT_BITS, GRADIENT_MAX, PROM_DEPTH, SUM_BITS

__all__ = ["Gradient"]


class Gradient(wiring.Component):
    """Sobel-Ratio gradient of every pixel of a raster of 8-bit pixels.

    Two 8-bit line buffers give the 3 × 3 window; the column sums ``Ls = NW + 2W + SW`` and
    ``Rs = NE + 2E + SE`` (10 bits) keep their upper 7 bits, which form the 14-bit address
    ``Ls >> 3 : Rs >> 3`` of a ROM of 16384 × 7 bits holding the whole gradient computation
    (:func:`~trinocular.hdl.tables.gradient_table`). Border pixels give 0.

    Parameters
    ----------
    width, height : int
        Frame size, at least 3 × 3.
    table : array of 16384 int
        The ROM contents, signed 7-bit words (−63 … 63), e.g. ``gradient_table(config)``.

    Members
    -------
    i : In(raster stream of 8-bit pixels)
        See :mod:`trinocular.hdl.raster`.
    o : Out(raster stream of signed 7-bit gradients)
        One element per input element; ``inside`` marks the pixels of a frame.

    The latency is :attr:`latency` = ``width + 1`` elements (one row and one pixel: the window's
    centre trails its lower right corner), and the output follows its input element by one clock
    cycle (the ROM's read register); the throughput is one pixel per clock cycle.

    Raises
    ------
    TypeError
        The frame size is not an integer of at least 3.
    ValueError
        The table does not have 16384 entries, or holds a value outside −63 … 63.
    """

    def __init__(self, width, height, table):
        check_size(width, height, min_width=3, min_height=3)
        table = np.asarray(table)
        if table.shape != (PROM_DEPTH,):
            raise ValueError(
                f"Gradient table must have {PROM_DEPTH} entries, not {table.shape}")
        if table.size and (table.min() < -GRADIENT_MAX or table.max() > GRADIENT_MAX):
            raise ValueError(
                f"Gradient table values must lie in -{GRADIENT_MAX}..{GRADIENT_MAX}, "
                f"not {int(table.min())}..{int(table.max())}")
        self._width = width
        self._height = height
        self._table = [int(v) for v in table]
        super().__init__({
            "i": In(raster_signature(input_layout(8))),
            "o": Out(raster_signature(output_layout(signed(GRADIENT_BITS)))),
        })

    @property
    def latency(self):
        """Elements between a pixel's input and its gradient's output."""
        return self._width + 1

    def elaborate(self, platform):
        m = Module()
        width, height = self._width, self._height
        step = self.i.valid
        pixel = self.i.payload.data

        m.submodules.lines = lines = LineBuffer(8, width, lines=2)
        m.d.comb += [lines.en.eq(step), lines.i.eq(pixel)]

        # The vertical 1-2-1 sum of the current column, centred on the row above the input.
        column = Signal(SUM_BITS)
        m.d.comb += column.eq(lines.o[1] + 2 * lines.o[0] + pixel)
        behind_1 = Signal(SUM_BITS)
        behind_2 = Signal(SUM_BITS)  # Ls of the centre; `column` is its Rs
        with m.If(step):
            m.d.sync += [behind_1.eq(column), behind_2.eq(behind_1)]

        m.submodules.rom = rom = memory.Memory(
            shape=signed(GRADIENT_BITS), depth=PROM_DEPTH, init=self._table)
        read = rom.read_port()
        m.d.comb += [
            read.addr.eq(Cat(column[3:], behind_2[3:])),  # (Ls >> 3) << 7 | (Rs >> 3)
            read.en.eq(step),
        ]

        m.submodules.tracker = tracker = RasterTracker(width, height, self.latency)
        m.d.comb += [tracker.step.eq(step), tracker.first.eq(self.i.payload.first)]
        border = Signal()
        m.d.sync += self.o.valid.eq(step)
        with m.If(step):
            m.d.sync += [
                border.eq((tracker.x == 0) | (tracker.x == width - 1) |
                          (tracker.y == 0) | (tracker.y == height - 1)),
                self.o.payload.first.eq(tracker.at_first),
                self.o.payload.inside.eq(tracker.inside),
            ]
        m.d.comb += self.o.payload.data.eq(Mux(border, 0, read.data))
        return m
