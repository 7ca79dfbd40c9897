"""Spatial gradient: two column sums address the 16K × 7 Sobel-Ratio PROM (§4.2, figure 3)."""

import numpy as np
from amaranth.hdl import Cat, Module, Mux, Signal, signed
from amaranth.lib import data, memory, wiring
from amaranth.lib.wiring import In, Out

from .line_buffer import LineBuffer
from .raster import RasterTracker, check_size, input_layout, output_layout, raster_signature
from .tables import ADDRESS_BITS, GRADIENT_BITS, GRADIENT_MAX, PROM_DEPTH, SUM_BITS

__all__ = ["Gradient", "timing"]

#: Registers between an element's input and its output: the PROM address, the PROM's read
#: register and the output register.
PIPELINE_CYCLES = 3


def timing(width):
    """``(latency, pipeline_cycles)`` of a :class:`Gradient` for frames ``width`` wide:
    ``width + 2`` elements and :data:`PIPELINE_CYCLES` (what its properties report, without an
    instance: the core's cycle formulas read it)."""
    return width + 2, PIPELINE_CYCLES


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

    The latency is :attr:`latency` = ``width + 2`` elements (one row and two pixels: the window's
    centre trails its lower right corner, whose column is registered as it arrives), and the
    output follows its input element by :attr:`pipeline_cycles` = 3 clock cycles (the PROM
    address, the PROM's read register and the output register); the throughput is one pixel
    per clock cycle.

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
        return timing(self._width)[0]

    @property
    def pipeline_cycles(self):
        """Clock cycles from an element's input to the output it steps out."""
        return timing(self._width)[1]

    def elaborate(self, platform):
        m = Module()
        width, height = self._width, self._height
        step = self.i.valid
        pixel = self.i.payload.data

        m.submodules.lines = lines = LineBuffer(8, width, lines=2)
        m.d.comb += [lines.en.eq(step), lines.i.eq(pixel)]

        # The window's newest column, registered as it arrives (so no block RAM output feeds
        # the adders), and its vertical 1-2-1 sum, centred on the row above the input's.
        top, middle, bottom = (Signal(8, name=n) for n in ("top", "middle", "bottom"))
        with m.If(step):
            m.d.sync += [top.eq(lines.o[1]), middle.eq(lines.o[0]), bottom.eq(pixel)]
        column = Signal(SUM_BITS)
        m.d.comb += column.eq(top + 2 * middle + bottom)
        behind_1 = Signal(SUM_BITS)
        behind_2 = Signal(SUM_BITS)  # Ls of the centre; `column` is its Rs
        with m.If(step):
            m.d.sync += [behind_1.eq(column), behind_2.eq(behind_1)]

        m.submodules.rom = rom = memory.Memory(
            shape=signed(GRADIENT_BITS), depth=PROM_DEPTH, init=self._table)
        read = rom.read_port(domain="comb")

        m.submodules.tracker = tracker = RasterTracker(width, height, self.latency)
        m.d.comb += [tracker.step.eq(step), tracker.first.eq(self.i.payload.first)]
        # Three registers (a block RAM's clock-to-output time is most of a 100 MHz cycle, so
        # no block RAM output feeds logic that feeds another): the PROM address, the PROM's
        # read register, the output register. `address`, `read` and `self.o` each carry the
        # pixel's border, first and inside flags along. A border pixel's gradient is zeroed
        # by the read register's synchronous reset, which the block RAM has, so that its
        # output goes to the output register through no logic (the PROM may be far away).
        flags = data.StructLayout({"valid": 1, "border": 1, "first": 1, "inside": 1})
        address = Signal(ADDRESS_BITS)
        at_address = Signal(flags)
        at_read = Signal(flags)
        m.d.sync += at_address.valid.eq(step)
        with m.If(step):
            m.d.sync += [
                address.eq(Cat(column[3:], behind_2[3:])),   # (Ls >> 3) << 7 | (Rs >> 3)
                at_address.border.eq((tracker.x == 0) | (tracker.x == width - 1) |
                                     (tracker.y == 0) | (tracker.y == height - 1)),
                at_address.first.eq(tracker.at_first),
                at_address.inside.eq(tracker.inside),
            ]
        prom = Signal(signed(GRADIENT_BITS), reset_less=True)   # the PROM's read register
        m.d.comb += read.addr.eq(address)
        m.d.sync += at_read.valid.eq(at_address.valid)
        with m.If(at_address.valid):
            m.d.sync += [at_read.eq(at_address), prom.eq(Mux(at_address.border, 0, read.data))]
        m.d.sync += self.o.valid.eq(at_read.valid)
        with m.If(at_read.valid):
            m.d.sync += [
                self.o.payload.data.eq(prom),
                self.o.payload.first.eq(at_read.first),
                self.o.payload.inside.eq(at_read.inside),
            ]
        return m
