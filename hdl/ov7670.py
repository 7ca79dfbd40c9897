"""An OV7670 sensor's pixel port (PCLK, VSYNC, HREF, 8-bit YUV 4:2:2 data) as a raster stream of
its luma, cropped to a window, with the sensor's line and frame geometry checked."""

from amaranth.hdl import Module, Signal
from amaranth.lib import cdc, wiring
from amaranth.lib.wiring import In, Out

from .raster import input_layout, raster_signature

__all__ = ["OV7670Port", "ov7670_signature", "min_pclk_divisor", "MIN_PCLK_DIVISOR",
           "BYTE_ORDERS", "GEOMETRY_ERROR_BITS", "VGA_FRAME_PCLKS"]

#: The YUV 4:2:2 byte orders the port reads (TSLB[3], COM13[0] = 1, 0 gives UYVY, the
#: sensor's default; 0, 0 gives YUYV), and for each the byte of a pixel's two that is its Y.
BYTE_ORDERS = {"UYVY": 1, "YUYV": 0}

#: PCLK periods of a VGA frame in YUV 4:2:2 (the datasheet's: 510 lines of 784 tP, 2 PCLK each):
#: at a 12.5 MHz PCLK, 15.6 frames/s.
VGA_FRAME_PCLKS = 510 * 1568

#: Width of :attr:`OV7670Port.geometry_errors` (it saturates).
GEOMETRY_ERROR_BITS = 8


def min_pclk_divisor(glitch_cycles):
    """The fewest system clocks per PCLK period that a port with ``glitch_cycles`` takes.

    Each PCLK level (high and low) must last at least ``glitch_cycles + 1`` system clocks: the
    glitch filter needs ``glitch_cycles`` samples of it, and the one more is the synchroniser's
    uncertainty at the edges, which also leaves data about a system clock of set-up and hold
    around the sample (data change on PCLK's falling edge, half a period from the sample)."""
    return 2 * (glitch_cycles + 1)


#: The fewest system clocks per PCLK period without the glitch filter (``glitch_cycles=1``):
#: a 24 MHz PCLK (VGA at 30 frames/s) needs a system clock of at least 96 MHz if its duty cycle
#: is exactly even, more for the sensor's duty-cycle error; a PCLK prescaled to 12 MHz (CLKRC)
#: leaves room for ``glitch_cycles`` up to 3 at 100 MHz.
MIN_PCLK_DIVISOR = min_pclk_divisor(1)


def ov7670_signature():
    """The pixel pins of an OV7670, as the sensor drives them: ``pclk``, ``vsync``, ``href``
    and ``data`` (D[7:0])."""
    return wiring.Signature({"pclk": Out(1), "vsync": Out(1), "href": Out(1), "data": Out(8)})


def _check_count(name, value, minimum):
    if isinstance(value, bool) or not isinstance(value, int) or value < minimum:
        what = "a positive integer" if minimum == 1 else f"an integer of at least {minimum}"
        raise TypeError(f"{name} must be {what}, not {value!r}")


class OV7670Port(wiring.Component):
    """One OV7670's pixel port, sampled with the system clock: the Y bytes of a crop window of
    each frame as a raster stream, and a check of the sensor's geometry.

    **Sampling.** The four inputs pass through two-flip-flop synchronisers (the board registers
    them in the I/O cells with ``io.FFBuffer``; that flip-flop may go metastable, the two
    after it let it settle). ``pclk`` then passes a glitch filter: a new level counts only once
    it has been seen for ``glitch_cycles`` system clocks in a row, so a spike shorter than that
    is ignored. ``href``, ``vsync`` and ``data`` are delayed to match, and each accepted rising
    edge takes them as they were at the first sample of ``pclk`` high, when the data (which
    change on the falling edge) have been stable for half a period. Each ``pclk`` level must
    last at least ``glitch_cycles + 1`` system clocks (:func:`min_pclk_divisor`).

    **Frames and lines.** A frame begins when VSYNC ends (goes inactive; ``vsync_negative``
    gives its polarity) and ends when VSYNC begins again. ``href`` and ``vsync`` are watched at
    every system clock, not only at PCLK edges, so a sensor whose PCLK stops during horizontal
    blank (COM10 bit 5) is read alike. In a frame, the bytes of each line (``href`` high) are
    counted from 0; byte ``2·x + BYTE_ORDERS[byte_order]`` is pixel ``x``'s Y, and the Y of
    pixels ``x ≤ X < x + width`` of lines ``y ≤ Y < y + height`` leave on ``o``, ``first`` on
    the window's first. Bytes outside frames (a frame under way at reset, lines during VSYNC)
    are ignored: after reset the first frame taken is the first whose VSYNC pulse the port
    sees end.

    **Geometry.** Every line of a frame must have ``2 · sensor_width`` bytes and a frame
    ``sensor_height`` lines, with no line running into the VSYNC edges. The first fault of a
    frame (a line of another length, when it ends; one line too many, when it starts; too few
    lines or a line under way, when VSYNC comes) pulses ``geometry_error`` and counts the frame
    in ``geometry_errors``; nothing more of the frame leaves on ``o``. The window's last pixel is
    held back until the frame has ended with the right geometry, so a frame with any fault
    never reaches ``o`` whole: the stereo core sees it cut short (or missing) and reports a
    camera fault for it, and takes the next good frame as usual. (``href`` and ``vsync`` are
    not filtered: a glitch on either is a line or frame edge, hence a fault of this kind.)

    The latency is :attr:`latency` = ``glitch_cycles + 2`` system clocks from a rising edge
    of ``pins.pclk`` to its pixel on ``o`` (two synchroniser stages, the filter's
    ``glitch_cycles − 1`` extra samples, the output register), except for each frame's last
    pixel, which leaves :attr:`latency` clocks after VSYNC begins on ``pins.vsync``. The
    throughput is one pixel per two PCLK periods.

    RESET# and PWDN are not driven here: the board ties them (or drives them from its sensor
    set-up sequence), as it gives XCLK.

    Parameters
    ----------
    sensor_width, sensor_height : int
        The sensor's active pixels per line and lines per frame (640 × 480, VGA).
    width, height : int or None
        The crop window's size; ``None`` for the sensor's.
    x, y : int or None
        The window's top-left pixel; ``None`` centres it (rounding towards the top left).
    byte_order : str
        ``"UYVY"`` (the default: Y on the odd bytes) or ``"YUYV"`` (Y on the even bytes).
    vsync_negative : bool
        VSYNC is active low (COM10 bit 1).
    glitch_cycles : int
        System clocks a ``pclk`` level must be seen before it counts (1: no filter).

    Members
    -------
    pins : In(:func:`ov7670_signature`)
        The sensor's pixel pins.
    o : Out(raster stream of 8-bit pixels)
        The window's Y of each frame in raster order, ``first`` on its first.
    geometry_error : Out(1)
        One-cycle pulse: a frame has just been found of the wrong geometry.
    geometry_errors : Out(:data:`GEOMETRY_ERROR_BITS`)
        Frames of the wrong geometry since reset (saturating).

    Raises
    ------
    TypeError
        A size, position or ``glitch_cycles`` that is not an integer in range;
        ``vsync_negative`` not a bool.
    ValueError
        A window that does not fit on the sensor; an unknown ``byte_order``.
    """

    def __init__(self, *, sensor_width=640, sensor_height=480, width=None, height=None,
                 x=None, y=None, byte_order="UYVY", vsync_negative=False, glitch_cycles=1):
        _check_count("Sensor width", sensor_width, 1)
        _check_count("Sensor height", sensor_height, 1)
        width = sensor_width if width is None else width
        height = sensor_height if height is None else height
        _check_count("Crop width", width, 1)
        _check_count("Crop height", height, 1)
        if width > sensor_width or height > sensor_height:
            raise ValueError(f"Crop window {width} x {height} is larger than the sensor's "
                             f"{sensor_width} x {sensor_height}")
        x = (sensor_width - width) // 2 if x is None else x
        y = (sensor_height - height) // 2 if y is None else y
        _check_count("Crop x", x, 0)
        _check_count("Crop y", y, 0)
        if x + width > sensor_width or y + height > sensor_height:
            raise ValueError(f"Crop window {width} x {height} at ({x}, {y}) does not fit on the "
                             f"sensor's {sensor_width} x {sensor_height}")
        if byte_order not in BYTE_ORDERS:
            raise ValueError(f"Byte order must be one of {', '.join(BYTE_ORDERS)}, not "
                             f"{byte_order!r}")
        if not isinstance(vsync_negative, bool):
            raise TypeError(f"vsync_negative must be True or False, not {vsync_negative!r}")
        _check_count("Glitch cycles", glitch_cycles, 1)
        self.sensor_width, self.sensor_height = sensor_width, sensor_height
        self.width, self.height, self.x, self.y = width, height, x, y
        self.byte_order = byte_order
        self.vsync_negative = vsync_negative
        self.glitch_cycles = glitch_cycles
        super().__init__({
            "pins": In(ov7670_signature()),
            "o": Out(raster_signature(input_layout(8))),
            "geometry_error": Out(1),
            "geometry_errors": Out(GEOMETRY_ERROR_BITS),
        })

    @property
    def latency(self):
        """System clocks from a rising edge of ``pins.pclk`` to its pixel on ``o``."""
        return self.glitch_cycles + 2

    @property
    def min_pclk_divisor(self):
        """The fewest system clocks per PCLK period this port takes (:func:`min_pclk_divisor`)."""
        return min_pclk_divisor(self.glitch_cycles)

    def elaborate(self, platform):
        m = Module()
        inactive = int(self.vsync_negative)
        pclk, href, vsync, data = Signal(), Signal(), Signal(init=inactive), Signal(8)
        for name, synced in (("pclk", pclk), ("href", href), ("vsync", vsync), ("data", data)):
            # Starting at VSYNC's inactive level, the synchroniser cannot fake a VSYNC pulse
            # (and with it the start of a frame already under way) as the design comes up.
            m.submodules[f"sync_{name}"] = cdc.FFSynchronizer(
                getattr(self.pins, name), synced, init=synced.init)

        # The filter accepts an edge glitch_cycles − 1 samples after the first one of the new
        # level: delay the others as much, so each edge reads them as at that first sample.
        for stage in range(self.glitch_cycles - 1):
            delayed = (Signal(name=f"href_{stage}", reset_less=True),
                       Signal(name=f"vsync_{stage}", init=inactive, reset_less=True),
                       Signal(8, name=f"data_{stage}", reset_less=True))
            m.d.sync += [delayed[0].eq(href), delayed[1].eq(vsync), delayed[2].eq(data)]
            href, vsync, data = delayed

        level = Signal()        # the filtered pclk
        change = pclk != level
        if self.glitch_cycles == 1:
            accept = change
        else:
            seen = Signal(range(self.glitch_cycles))    # samples of pclk at the new level
            accept = change & (seen == self.glitch_cycles - 1)
            m.d.sync += seen.eq(0)
            with m.If(change & ~accept):
                m.d.sync += seen.eq(seen + 1)
        with m.If(accept):
            m.d.sync += level.eq(pclk)
        rise = accept & pclk

        self._geometry(m, rise, href, vsync ^ inactive, data)
        return m

    def _geometry(self, m, rise, href, active, data):
        """The line and frame counters, their checks, the crop and the output."""
        line_bytes, lines = 2 * self.sensor_width, self.sensor_height
        last_href, last_active = Signal(), Signal()
        m.d.sync += [last_href.eq(href), last_active.eq(active)]
        line_start, line_end = href & ~last_href, ~href & last_href
        frame_start, frame_end = ~active & last_active, active & ~last_active

        in_frame = Signal()
        spoilt = Signal()       # a fault has been seen in this frame: it leaves no more pixels
        count = Signal(range(line_bytes + 2))      # bytes of the line, up to one too many
        line = Signal(range(lines + 2))            # lines of the frame ended, likewise
        with m.If(line_end):
            m.d.sync += count.eq(0)
        with m.Elif(rise & href & (count != line_bytes + 1)):
            m.d.sync += count.eq(count + 1)
        with m.If(frame_start):
            m.d.sync += line.eq(0)
        with m.Elif(in_frame & line_end & (line != lines + 1)):
            m.d.sync += line.eq(line + 1)

        # A line under way as VSYNC ends began outside the frame: the frame cannot be whole.
        # (One that begins as VSYNC ends is the frame's: its bytes come half a PCLK later.)
        bad_start = frame_start & last_href
        bad_line = in_frame & line_end & (count != line_bytes)
        extra_line = in_frame & line_start & (line >= lines)
        bad_end = in_frame & frame_end & ((line != lines) | href | last_href)
        fault = Signal()
        m.d.comb += fault.eq(bad_start | ((bad_line | extra_line | bad_end) & ~spoilt))
        m.d.sync += self.geometry_error.eq(fault)
        with m.If(fault & (self.geometry_errors != 2 ** GEOMETRY_ERROR_BITS - 1)):
            m.d.sync += self.geometry_errors.eq(self.geometry_errors + 1)
        with m.If(frame_start):
            m.d.sync += [in_frame.eq(1), spoilt.eq(bad_start)]
        with m.Elif(frame_end):
            m.d.sync += in_frame.eq(0)
        with m.Elif(fault):
            m.d.sync += spoilt.eq(1)

        column, phase = count[1:], count[0]
        x0, y0 = self.x, self.y
        x1, y1 = x0 + self.width - 1, y0 + self.height - 1
        inside = ((phase == BYTE_ORDERS[self.byte_order]) & (column >= x0) & (column <= x1) &
                  (line >= y0) & (line <= y1))
        is_first = (column == x0) & (line == y0)
        is_last = (column == x1) & (line == y1)
        held, held_first, held_valid = Signal(8), Signal(), Signal()
        m.d.sync += self.o.valid.eq(0)
        with m.If(frame_end):
            # The frame's geometry is known now: its last pixel goes only if it was right.
            with m.If(held_valid & in_frame & ~spoilt & ~bad_end):
                m.d.sync += [self.o.valid.eq(1), self.o.payload.data.eq(held),
                             self.o.payload.first.eq(held_first)]
            m.d.sync += held_valid.eq(0)
        with m.Elif(rise & href & in_frame & ~spoilt & inside):
            with m.If(is_last):
                m.d.sync += [held.eq(data), held_first.eq(is_first), held_valid.eq(1)]
            with m.Else():
                m.d.sync += [self.o.valid.eq(1), self.o.payload.data.eq(data),
                             self.o.payload.first.eq(is_first)]
