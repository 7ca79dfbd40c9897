"""A parallel camera port (pixel clock, frame valid, line valid, 8-bit data) as a raster stream."""

from amaranth.hdl import Module, Signal
from amaranth.lib import cdc, wiring
from amaranth.lib.wiring import In, Out

from .raster import input_layout, raster_signature

__all__ = ["CameraPort", "camera_signature", "MIN_PIXEL_DIVISOR"]

#: The pixel clock may be at most this fraction of the system clock (synchroniser and edge).
MIN_PIXEL_DIVISOR = 4


def camera_signature():
    """The pins of a parallel camera, as the camera drives them: ``pclk``, ``fv`` (frame
    valid, VSYNC), ``lv`` (line valid, HREF) and ``data`` (8 bits)."""
    return wiring.Signature({"pclk": Out(1), "fv": Out(1), "lv": Out(1), "data": Out(8)})


class CameraPort(wiring.Component):
    """One camera's parallel port, sampled with the system clock, as a raster stream.

    The port's four inputs pass through two-flip-flop synchronisers (the camera's pixel clock
    is not the system clock); at each rising edge of the synchronised ``pclk`` the synchronised
    ``fv``, ``lv`` and ``data`` are taken, and a pixel leaves on ``o`` when ``fv`` and ``lv``
    are both high. The first pixel after ``fv`` rises carries ``first`` (a frame already under
    way at reset is passed on without it, as the tail of an unknown frame). So ``data`` must be
    stable from two system clocks before each pixel clock's rising edge to two after, which a
    camera that changes it on the falling edge meets with a pixel clock of at most a quarter of
    the system clock (:data:`MIN_PIXEL_DIVISOR`).

    The latency is :attr:`latency` = 3 system clocks from a pixel clock's rising edge to
    ``o.valid`` (two synchroniser stages and the output register); the throughput is one pixel
    per pixel clock.

    Members
    -------
    pins : In(:func:`camera_signature`)
        The camera's pins.
    o : Out(raster stream of 8-bit pixels)
        The pixels of each frame in raster order, ``first`` on the first.
    """

    pins: In(camera_signature())
    o: Out(raster_signature(input_layout(8)))

    @property
    def latency(self):
        """System clocks from a rising edge of ``pins.pclk`` to its pixel on ``o``."""
        return 3

    def elaborate(self, platform):
        m = Module()
        pclk, fv, lv = Signal(), Signal(), Signal()
        data = Signal(8)
        for name, pin, synced in (("pclk", self.pins.pclk, pclk), ("fv", self.pins.fv, fv),
                                  ("lv", self.pins.lv, lv), ("data", self.pins.data, data)):
            m.submodules[f"sync_{name}"] = cdc.FFSynchronizer(pin, synced)

        last_pclk = Signal()
        # As if fv had been high before reset: a frame under way at reset is not taken for a
        # new one (it would be short); the first frame is the first after fv has been low.
        last_fv = Signal(init=1)
        new_frame = Signal()   # fv has risen; the next pixel is the frame's first
        m.d.sync += last_pclk.eq(pclk)
        rising = pclk & ~last_pclk
        m.d.sync += self.o.valid.eq(0)
        with m.If(rising):
            m.d.sync += last_fv.eq(fv)
            with m.If(fv & ~last_fv):
                m.d.sync += new_frame.eq(1)
            with m.If(fv & lv):
                m.d.sync += [
                    self.o.valid.eq(1),
                    self.o.payload.data.eq(data),
                    self.o.payload.first.eq(new_frame | ~last_fv),
                    new_frame.eq(0),
                ]
        return m
