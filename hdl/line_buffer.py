"""Line buffer: the rows above the current pixel, from one block memory."""

from amaranth.hdl import Module, Mux, Shape, Signal
from amaranth.lib import data, memory, wiring
from amaranth.lib.wiring import In, Out

from .memories import NO_COLLISIONS, assert_no_collision, read_value

__all__ = ["LineBuffer"]


class LineBuffer(wiring.Component):
    """The values ``1 … lines`` rows above the current column of a raster.

    One memory of ``length`` words, each word the column's last ``lines`` values side by side:
    on every enabled cycle the unit writes the incoming value into the word of the current
    column, shifting the older rows along, and moves to the next column, wrapping after
    ``length``. The read is synchronous (block-RAM friendly): the word of the *next* column is
    read while the current one is written, so it is ready when that column comes.

    Parameters
    ----------
    shape : shape-castable
        Shape of one value (8 bits for pixels, 1 or 2 for edge bits).
    length : int
        Values per line (the frame width), at least 2.
    lines : int
        Rows kept above the current one, at least 1.

    Members
    -------
    en : In(1)
        Advance: ``i`` is the value of the current column, and the next column comes next.
    i : In(shape)
        The current value.
    o : Out(ArrayLayout(shape, lines))
        ``o[k]`` is the value ``k + 1`` rows above the current column, i.e. written
        ``(k + 1) · length`` enabled cycles ago (zero until then).

    The output belongs to the current column in the same cycle (no latency in enabled cycles),
    and the throughput is one value per clock cycle. The memory holds ``length × lines × width``
    bits.

    Raises
    ------
    TypeError
        ``length`` or ``lines`` is not an integer in range.
    """

    def __init__(self, shape, length, lines=1):
        Shape.cast(shape)
        if isinstance(length, bool) or not isinstance(length, int) or length < 2:
            raise TypeError(f"Line length must be an integer of at least 2, not {length!r}")
        if isinstance(lines, bool) or not isinstance(lines, int) or lines < 1:
            raise TypeError(f"Number of lines must be a positive integer, not {lines!r}")
        self._shape = shape
        self._length = length
        self._lines = lines
        super().__init__({
            "en": In(1),
            "i": In(shape),
            "o": Out(data.ArrayLayout(shape, lines)),
        })

    @property
    def length(self):
        return self._length

    @property
    def lines(self):
        return self._lines

    @property
    def memory_bits(self):
        """Bits of memory the buffer uses."""
        return self._length * self._lines * Shape.cast(self._shape).width

    def elaborate(self, platform):
        m = Module()
        word = data.ArrayLayout(self._shape, self._lines)
        # The word read is never the one written in the same cycle (below): no read-before-write
        # emulation (`hdl/memories.py`), hence the explicit register.
        m.submodules.memory = mem = memory.Memory(shape=word, depth=self._length, init=[],
                                                  attrs=NO_COLLISIONS)
        read = mem.read_port(domain="comb")
        rd_data = Signal(word, reset_less=True)   # the block RAM's output register
        wr = mem.write_port()

        column = Signal(range(self._length))
        following = Signal.like(column)
        m.d.comb += following.eq(Mux(column == self._length - 1, 0, column + 1))
        with m.If(self.en):
            m.d.sync += column.eq(following)

        # rd_data always holds the word of `column`: it was read when the previous column was
        # written, and `following` is never the column written in the same cycle (length >= 2).
        with m.If(self.en):
            m.d.sync += rd_data.eq(read_value(read, wr))
        assert_no_collision(m, platform, read, wr, self.en)
        m.d.comb += [
            read.addr.eq(following),
            self.o.eq(rd_data),
            wr.addr.eq(column),
            wr.en.eq(self.en),
        ]
        m.d.comb += wr.data[0].eq(self.i)
        for k in range(1, self._lines):
            m.d.comb += wr.data[k].eq(rd_data[k - 1])
        return m

