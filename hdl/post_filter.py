"""Post filtering: histogram of D, ±w window, threshold, nearest peak, distance (§4.1, fig. 2)."""

from amaranth.hdl import Cat, Module, Mux, Signal
from amaranth.lib import data, memory, stream, wiring
from amaranth.lib.wiring import In, Out

from .config import require_config
from .matcher import match_layout
from .tables import DISTANCE_BITS, distance_table, lateral_limit_table

__all__ = ["PostFilter", "result_layout", "histogram_layout", "max_cycles_to_done"]


def result_layout(config):
    """The post filter's result: nearest disparity, found flag, peak count, distance in cm."""
    return data.StructLayout({
        "nearest_disparity": range(config.max_disparity + 1),
        "found": 1,
        "peak_count": range(config.width * config.height + 1),
        "distance_cm": DISTANCE_BITS,
    })


def histogram_layout(config):
    """One bin of the histogram stream: ``count`` of bin ``d``, ``first`` on ``d = 0``."""
    return data.StructLayout({"count": range(config.width * config.height + 1), "first": 1})


def max_cycles_to_done(config):
    """:attr:`PostFilter.max_cycles_to_done` of ``config``."""
    # A peak d* in min_disparity … min_disparity + w: entering the scan, a scan of
    # Dmax − d* + w + 2 cycles, a locate of d* + w − min_disparity + 1, the table lookup, the
    # `done` register. Finding nothing takes w + 1 cycles less.
    return config.max_disparity - config.min_disparity + 2 * config.histogram_window + 6


class PostFilter(wiring.Component):
    """The nearest object from the D / V map of a frame: :func:`trinocular.sim.model.histogram`,
    :func:`~trinocular.sim.model.window_histogram` and :func:`~trinocular.sim.model.nearest_peak`.

    While the map streams in, matched pixels inside the region of interest and the lateral gate
    are counted into ``H[d]`` (a memory of ``Dmax + 1`` counters, read and written in the same
    cycle). After the frame's last pixel:

    1. *scan*, one disparity per cycle from ``Dmax`` down: a running sum gives ``Hw[d]``, and a
       window of three keys ``(Hw, H)`` tests the peak rule at ``d + 1``; the first ``d*`` that
       passes is the nearest peak (at most ``Dmax − min_disparity + w + 2`` cycles);
    2. *locate*, the bin of the largest ``H`` in ``d* − w … d* + w``, nearest on ties
       (``2w + 1`` cycles or fewer);
    3. the distance-table lookup; ``result`` is updated and ``done`` is high for one cycle;
    4. *read out*, ``H[0 … Dmax]`` leave on ``histogram`` and are cleared, one per cycle.

    ``busy`` is high from the frame's last pixel to the end of the read-out; a frame must not
    start arriving before it falls (the stereo core holds the matcher meanwhile).

    Parameters
    ----------
    config : StereoConfig
        Size, ``max_disparity``, ``roi``, ``lane_half_width_m`` (the lateral gate), ``baseline_m``,
        ``histogram_window``, ``histogram_threshold``, ``min_disparity``, ``focal_px``.

    Members
    -------
    i : In(always-ready stream of :func:`~trinocular.hdl.matcher.match_layout`)
        The D / V / M map of a frame, in raster order, ``first`` on pixel ``(0, 0)``.
    result : Out(:func:`result_layout`)
        The last frame's result, held until the next one.
    done : Out(1)
        ``result`` has just been updated.
    histogram : Out(always-ready stream of :func:`histogram_layout`)
        The last frame's ``H[0 … Dmax]``, after ``done``.
    busy : Out(1)
        Between a frame's last pixel and the end of its read-out.

    Raises
    ------
    TypeError
        ``config`` is not a :class:`StereoConfig`.
    """

    def __init__(self, config):
        self._config = require_config(config)
        super().__init__({
            "i": In(stream.Signature(match_layout(config), always_ready=True)),
            "result": Out(result_layout(config)),
            "done": Out(1),
            "histogram": Out(stream.Signature(histogram_layout(config), always_ready=True)),
            "busy": Out(1),
        })

    @property
    def max_cycles_to_done(self):
        """Most cycles from a frame's last pixel to ``done``."""
        return max_cycles_to_done(self._config)

    @property
    def readout_cycles(self):
        """Cycles of the histogram read-out after ``done``."""
        return self._config.max_disparity + 1

    def elaborate(self, platform):
        m = Module()
        c = self._config
        width, height = c.width, c.height
        dmax, dmin, w = c.max_disparity, c.min_disparity, c.histogram_window
        count_shape = range(width * height + 1)
        x0, y0, x1, y1 = c.roi_box

        m.submodules.bins = bins = memory.Memory(shape=count_shape, depth=dmax + 1, init=[])
        add_port = bins.read_port(domain="comb")
        sub_port = bins.read_port(domain="comb")
        key_port = bins.read_port(domain="comb")
        write = bins.write_port()
        m.submodules.limits = limits = memory.Memory(
            shape=range(2 * width + 1), depth=dmax + 1,
            init=[int(v) for v in lateral_limit_table(c)])
        limit_port = limits.read_port(domain="comb")
        m.submodules.distances = distances = memory.Memory(
            shape=DISTANCE_BITS, depth=dmax + 1, init=[int(v) for v in distance_table(c)])
        distance_port = distances.read_port(domain="comb")

        # --- counting, while the map streams in ---------------------------------------------
        x = Signal(range(width))
        y = Signal(range(height))
        px = Mux(self.i.payload.first, 0, x)
        py = Mux(self.i.payload.first, 0, y)
        last = Signal()
        m.d.comb += last.eq(self.i.valid & (px == width - 1) & (py == height - 1))
        with m.If(self.i.valid):
            with m.If(px == width - 1):
                m.d.sync += [x.eq(0), y.eq(Mux(py == height - 1, 0, py + 1))]
            with m.Else():
                m.d.sync += [x.eq(px + 1), y.eq(py)]
        d_in = self.i.payload.disparity
        offset = Signal(range(2 * width))        # |2x − (W − 1)|
        m.d.comb += [
            offset.eq(Mux(2 * px >= width - 1, 2 * px - (width - 1), (width - 1) - 2 * px)),
            limit_port.addr.eq(d_in),
        ]
        inside = [px >= x0] if x0 > 0 else []       # (no always-true comparisons in the RTL)
        inside += [px < x1] if x1 < width else []
        inside += [py >= y0] if y0 > 0 else []
        inside += [py < y1] if y1 < height else []
        counted = Signal()
        m.d.comb += counted.eq(self.i.valid & self.i.payload.match & (offset <= limit_port.data) &
                               Cat(1, *inside).all())

        # --- after the frame ----------------------------------------------------------------
        j = Signal(range(-w - 2, dmax + 1))      # the scan adds H[j]; Hw is then that of j + w
        running_sum = Signal(count_shape)
        key = data.StructLayout({"h": count_shape, "hw": count_shape})  # compared as {Hw, H}
        keys = [Signal(key, name=f"key_{k}") for k in range(2)]        # key(d+1), key(d+2)
        peak = Signal(range(dmax + 1))
        peak_count = Signal(count_shape)
        found = Signal()
        best = Signal(range(dmax + 1))
        best_count = Signal(count_shape)
        probe = Signal(range(-w - 1, dmax + 1))  # locate: the bin being looked at
        readout = Signal(range(dmax + 2))

        m.d.sync += [self.done.eq(0), self.histogram.valid.eq(0)]
        with m.FSM():
            with m.State("COUNT"):
                m.d.comb += [add_port.addr.eq(d_in), write.addr.eq(d_in),
                             write.data.eq(add_port.data + 1), write.en.eq(counted)]
                with m.If(last):
                    m.d.sync += [j.eq(dmax), running_sum.eq(0), found.eq(0),
                                 keys[0].eq(0), keys[1].eq(0)]
                    m.next = "SCAN"

            with m.State("SCAN"):
                m.d.comb += self.busy.eq(1)
                d = j + w
                far = j + 2 * w + 1
                add = Mux((j >= 0) & (j <= dmax), add_port.data, 0)
                sub = Mux(far <= dmax, sub_port.data, 0)
                m.d.comb += [add_port.addr.eq(j), sub_port.addr.eq(far), key_port.addr.eq(d)]
                hw = Signal(count_shape)
                m.d.comb += hw.eq(running_sum + add - sub)
                here = Signal(key)           # key(d): (0, 0) outside 0 … Dmax
                with m.If((d >= 0) & (d <= dmax)):
                    m.d.comb += [here.hw.eq(hw), here.h.eq(key_port.data)]
                m.d.sync += [running_sum.eq(hw), keys[0].eq(here), keys[1].eq(keys[0])]
                # The peak rule at d + 1 = the candidate: key(d+1) > key(d+2), >= key(d).
                candidate = d + 1
                passes = ((keys[0].hw > c.histogram_threshold) &
                          (keys[0].as_value() > keys[1].as_value()) &
                          (keys[0].as_value() >= here.as_value()) &
                          (candidate >= dmin) & (candidate <= dmax))
                with m.If(passes):
                    m.d.sync += [found.eq(1), peak.eq(candidate), peak_count.eq(keys[0].hw),
                                 probe.eq(Mux(candidate + w > dmax, dmax, candidate + w)),
                                 best_count.eq(0)]
                    m.next = "LOCATE"
                with m.Elif(candidate <= dmin):
                    m.next = "RESULT"
                with m.Else():
                    m.d.sync += j.eq(j - 1)

            with m.State("LOCATE"):
                m.d.comb += [self.busy.eq(1), key_port.addr.eq(probe)]
                high = Mux(peak + w > dmax, dmax, peak + w)
                low = Mux(peak - w < dmin, dmin, peak - w)
                # Strictly greater replaces: on ties the first seen, the nearest, stays.
                with m.If((probe == high) | (key_port.data > best_count)):
                    m.d.sync += [best.eq(probe), best_count.eq(key_port.data)]
                with m.If(probe <= low):
                    m.next = "RESULT"
                with m.Else():
                    m.d.sync += probe.eq(probe - 1)

            with m.State("RESULT"):
                m.d.comb += [self.busy.eq(1), distance_port.addr.eq(best)]
                m.d.sync += [
                    self.result.nearest_disparity.eq(Mux(found, best, 0)),
                    self.result.found.eq(found),
                    self.result.peak_count.eq(Mux(found, peak_count, 0)),
                    self.result.distance_cm.eq(Mux(found, distance_port.data, 0)),
                    self.done.eq(1),
                    readout.eq(0),
                ]
                m.next = "READOUT"

            with m.State("READOUT"):
                m.d.comb += [self.busy.eq(1), add_port.addr.eq(readout),
                             write.addr.eq(readout), write.data.eq(0), write.en.eq(1)]
                m.d.sync += [
                    self.histogram.valid.eq(1),
                    self.histogram.payload.count.eq(add_port.data),
                    self.histogram.payload.first.eq(readout == 0),
                    readout.eq(readout + 1),
                ]
                with m.If(readout == dmax):
                    m.next = "COUNT"
        return m
