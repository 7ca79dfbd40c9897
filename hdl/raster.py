"""The raster stream every feature-extraction unit speaks, and the position tracker behind it.

A *raster stream* is an :class:`amaranth.lib.stream` of elements in raster order (row by row, left
to right), one element per transfer, ``first`` marking pixel ``(0, 0)`` of a frame. It is always
ready: cameras cannot be held off. A window unit (gradient, thinning, segment filter) advances one
position per input element and, in the same step, emits the output of the pixel ``latency``
elements behind, so its outputs keep the input's pace and order whatever the gaps between
transfers. Its output stream therefore has one element per input element, with an ``inside``
flag that tells the pixels of a frame from the lead-in and run-out around them.

To push a frame's last ``latency`` outputs out, the producer sends ``latency`` more elements of
any value (``first`` low) or starts the next frame; the feature extractor does it by itself.
Element values after a frame never reach an output that belongs to it: every window masks what
lies outside the image by the position of its centre.
"""

from amaranth.hdl import Elaboratable, Module, Signal
from amaranth.lib import data, stream

from .config import SUPPORT_MAGNITUDE_SHIFT
from .tables import GRADIENT_BITS

__all__ = [
    "EDGE_LAYOUT", "MAGNITUDE_BITS", "segment_layout", "input_layout", "output_layout",
    "raster_signature", "check_size",
    "RasterTracker",
]

#: One pixel's edge bits, one per polarity (§4.2: positive and negative edges are kept apart).
EDGE_LAYOUT = data.StructLayout({"pos": 1, "neg": 1})

#: Bits of the gradient magnitude the support rule reads, ``|g| >> SUPPORT_MAGNITUDE_SHIFT``
#: (the PROM's signed 7-bit values saturate at ±63: ``|g|`` has 6 bits).
MAGNITUDE_BITS = GRADIENT_BITS - 1 - SUPPORT_MAGNITUDE_SHIFT


def segment_layout(config):
    """One pixel's segment bits as the feature extractor sends them to the matcher:
    :data:`EDGE_LAYOUT`, and with the ``support`` pixel rule (docs/model.md §2.2) the pixel's
    gradient magnitude beside them, ``|g| >> SUPPORT_MAGNITUDE_SHIFT`` (:data:`MAGNITUDE_BITS`)."""
    if config.pixel_rule != "support":
        return EDGE_LAYOUT
    return data.StructLayout({"pos": 1, "neg": 1, "magnitude": MAGNITUDE_BITS})


def input_layout(shape):
    """Payload of a raster stream entering a unit: ``data`` and the start-of-frame ``first``."""
    return data.StructLayout({"data": shape, "first": 1})


def output_layout(shape):
    """Payload leaving a window unit: ``data``, ``first`` and ``inside`` (a pixel of a frame)."""
    return data.StructLayout({"data": shape, "first": 1, "inside": 1})


def raster_signature(layout):
    """An always-ready stream signature carrying ``layout``."""
    return stream.Signature(layout, always_ready=True)


def check_size(width, height, *, min_width, min_height):
    """Validate a frame size the way every unit does, before ``super().__init__``."""
    if isinstance(width, bool) or not isinstance(width, int) or width < min_width:
        raise TypeError(f"Frame width must be an integer of at least {min_width}, not {width!r}")
    if isinstance(height, bool) or not isinstance(height, int) or height < min_height:
        raise TypeError(
            f"Frame height must be an integer of at least {min_height}, not {height!r}")


class RasterTracker(Elaboratable):
    """Position of a window unit's output pixel, ``latency`` elements behind its input.

    Parameters
    ----------
    width, height : int
        Frame size.
    latency : int
        Elements between an input and the output of the same pixel, at least 1.

    Attributes
    ----------
    step : Signal, in
        An element is transferred (the unit advances).
    first : Signal, in
        The element being transferred is pixel ``(0, 0)`` of a frame.
    x, y : Signal, out
        Position of the pixel whose output the unit produces at this step.
    inside : Signal, out
        That pixel belongs to a frame (after its ``first`` and before its ``width · height``-th).
    at_first : Signal, out
        That pixel is ``(0, 0)``.

    A new ``first`` must not come sooner than ``latency`` elements after the previous one, which
    a frame of ``width · height ≥ latency`` pixels guarantees.
    """

    def __init__(self, width, height, latency):
        assert latency >= 1
        self._width = width
        self._height = height
        self._latency = latency
        self.step = Signal()
        self.first = Signal()
        self.x = Signal(range(width))
        self.y = Signal(range(height))
        self.inside = Signal()
        self.at_first = Signal()

    def elaborate(self, platform):
        m = Module()
        start = Signal()  # the next step's output pixel is (0, 0)
        if self._latency == 1:
            m.d.comb += start.eq(self.first)
        else:
            countdown = Signal(range(self._latency))
            m.d.comb += start.eq(countdown == 1)
            with m.If(self.step):
                with m.If(self.first):
                    m.d.sync += countdown.eq(self._latency - 1)
                with m.Elif(countdown != 0):
                    m.d.sync += countdown.eq(countdown - 1)

        m.d.comb += self.at_first.eq(self.inside & (self.x == 0) & (self.y == 0))
        with m.If(self.step):
            with m.If(start):
                m.d.sync += [self.x.eq(0), self.y.eq(0), self.inside.eq(1)]
            with m.Elif(self.x == self._width - 1):
                m.d.sync += self.x.eq(0)
                with m.If(self.y == self._height - 1):
                    m.d.sync += [self.y.eq(0), self.inside.eq(0)]
                with m.Else():
                    m.d.sync += self.y.eq(self.y + 1)
            with m.Else():
                m.d.sync += self.x.eq(self.x + 1)
        return m
