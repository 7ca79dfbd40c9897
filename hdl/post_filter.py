"""Post filtering: histogram of D, ±w window, threshold, nearest peak, distance (§4.1, fig. 2)."""

from amaranth.hdl import Cat, Module, Mux, Signal
from amaranth.lib import data, memory, stream, wiring
from amaranth.lib.wiring import In, Out

from .config import require_config
from .matcher import match_layout
from .tables import (
    DISTANCE_BITS,
    SUPPORT_MAX,
    distance_table,
    head_row_table,
    lateral_limit_table,
    road_row_table,
)

__all__ = ["PostFilter", "result_layout", "histogram_layout", "histogram_fields",
           "max_cycles_to_done"]


def result_layout(config):
    """The post filter's result: nearest disparity (a step), found flag, peak count, distance
    in cm."""
    return data.StructLayout({
        "nearest_disparity": range(config.disparities),
        "found": 1,
        "peak_count": range(config.width * config.height + 1),
        "distance_cm": DISTANCE_BITS,
    })


def bin_layout(config):
    """One bin as the post filter keeps it: ``count``, and with the geometry check ``feet`` and
    ``heads``, its foot and head pixels saturating at :data:`~trinocular.hdl.tables.SUPPORT_MAX`
    (:func:`trinocular.sim.model.histogram_support`)."""
    fields = {"count": range(config.width * config.height + 1)}
    if config.geometry_check:
        fields.update(feet=range(SUPPORT_MAX + 1), heads=range(SUPPORT_MAX + 1))
    return data.StructLayout(fields)


def histogram_layout(config):
    """One bin of the histogram stream: the fields of :func:`bin_layout`, ``first`` on
    ``d = 0``."""
    return data.StructLayout({**dict(bin_layout(config).members), "first": 1})


def histogram_fields(config):
    """The fields of a :func:`histogram_layout` bin besides ``first``: ``count``, and with the
    geometry check ``feet`` and ``heads``."""
    return list(bin_layout(config).members)


def max_cycles_to_done(config):
    """:attr:`PostFilter.max_cycles_to_done` of ``config``."""
    # A peak d* in min_disparity … min_disparity + w: the two counting stages, entering the
    # scan, a scan of Dmax − d* + w + 4 cycles (two of them the pipeline's), a locate of
    # d* + w − min_disparity + 2 (one of them the read's), the table lookup, the `done`
    # register. Finding nothing takes w + 2 cycles less.
    return config.max_step - config.min_step + 2 * config.histogram_window + 11


class PostFilter(wiring.Component):
    """The nearest object from the D / V map of a frame: :func:`trinocular.sim.model.histogram`,
    :func:`~trinocular.sim.model.window_histogram` and :func:`~trinocular.sim.model.nearest_peak`.

    While the map streams in, matched pixels inside the region of interest and the lateral gate
    are counted into ``H[d]`` (a memory of ``Dmax + 1`` counters, read and written in the same
    cycle). After the frame's last pixel:

    (With ``half_disparities`` every ``d`` here is a disparity step and ``Dmax`` and
    ``min_disparity`` are counted in steps: ``2 · Dmax + 1`` bins.)

    1. *scan*, one disparity per cycle from ``Dmax`` down: a running sum gives ``Hw[d]``, and a
       window of three keys ``(Hw, H)`` tests the peak rule at ``d + 1``; the first ``d*`` that
       passes is the nearest peak (at most ``Dmax − min_disparity + w + 4`` cycles: the reads,
       the sum and the rule are three pipeline stages);
    2. *locate*, the bin of the largest ``H`` in ``d* − w … d* + w``, nearest on ties
       (``2w + 2`` cycles or fewer);
    3. the distance-table lookup; ``result`` is updated and ``done`` is high for one cycle;
    4. *read out*, ``H[0 … Dmax]`` leave on ``histogram`` and are cleared, one per cycle.

    With the geometry check (``min_object_height_m``, docs/model.md §3.1) each bin also counts
    its foot and head pixels (a pixel's row compared with two tables by its bin, the counts
    kept beside ``H[d]`` in the same word, saturating), the scan sums them over the window
    as it sums ``Hw`` and passes over a candidate that does not stand on the road, and the
    read-out sends them with the counts.

    After reset the bins are cleared first, in case a reset came while a frame was being
    counted: ``clearing`` is high for ``Dmax + 1`` cycles, and no pixel may arrive meanwhile
    (in the stereo core none can: a map's first pixel leaves the matcher a row group and the
    feature extractors' latency, more than the ``Dmax + 1 < W / 2`` bins, or the
    ``2 · Dmax + 1 < W`` steps, after a frame starts).

    ``busy`` is high from the frame's last pixel to the end of the read-out; a frame must not
    start arriving before it falls (the stereo core holds the matcher meanwhile).

    Parameters
    ----------
    config : StereoConfig
        Size, ``max_disparity``, ``roi``, ``lane_half_width_m`` (the lateral gate), ``baseline_m``,
        ``histogram_window``, ``histogram_threshold``, ``min_disparity``, ``focal_px``; the
        geometry check's ``min_object_height_m``, ``road_tolerance_m``, ``near_tolerance_m``,
        ``standing_pixels`` and ``camera_height_m``.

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
    clearing : Out(1)
        The bins are being cleared after reset.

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
            "clearing": Out(1),
        })

    @property
    def max_cycles_to_done(self):
        """Most cycles from a frame's last pixel to ``done``."""
        return max_cycles_to_done(self._config)

    @property
    def readout_cycles(self):
        """Cycles of the histogram read-out after ``done``."""
        return self._config.disparities

    def elaborate(self, platform):
        m = Module()
        c = self._config
        width, height = c.width, c.height
        # Bins are disparity steps: Dmax and min_disparity in steps (StereoConfig.max_step).
        dmax, dmin, w = c.max_step, c.min_step, c.histogram_window
        count_shape = range(width * height + 1)
        x0, y0, x1, y1 = c.roi_box

        geometry = c.geometry_check
        word = bin_layout(c)
        m.submodules.bins = bins = memory.Memory(shape=word, depth=dmax + 1, init=[])
        add_port = bins.read_port(domain="comb")   # counting
        write = bins.write_port()
        m.submodules.limits = limits = memory.Memory(
            shape=range(2 * width + 1), depth=dmax + 1,
            init=[int(v) for v in lateral_limit_table(c)])
        limit_port = limits.read_port(domain="comb")
        m.submodules.distances = distances = memory.Memory(
            shape=DISTANCE_BITS, depth=dmax + 1, init=[int(v) for v in distance_table(c)])
        distance_port = distances.read_port(domain="comb")
        if geometry:
            # The two row tables by bin are ROMs made logic (read in the counting stage (a)).
            table = {"rom_style": "logic"}
            m.submodules.road_rows = road_rows = memory.Memory(
                shape=range(height), depth=dmax + 1, init=[int(v) for v in road_row_table(c)],
                attrs=table)
            m.submodules.head_rows = head_rows = memory.Memory(
                shape=range(-1, height), depth=dmax + 1, init=[int(v) for v in head_row_table(c)],
                attrs=table)
            road_port = road_rows.read_port(domain="comb")
            head_port = head_rows.read_port(domain="comb")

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
        # Two stages, so that no memory read feeds an adder that feeds a memory write: (a) the
        # pixel registered (and, with the geometry check, its row compared with its bin's two
        # row tables); (b) its bin read, and written back plus one at the end of the cycle.
        # The bin of (b) is forwarded when (a) holds the same bin (the memory has not been
        # written yet when (a) reads it).
        a_d = Signal.like(d_in)
        a_counted = Signal()
        a_last = Signal()
        a_y = Signal.like(y)
        b_d = Signal.like(d_in)
        b_counted = Signal()
        b_last = Signal()
        b_bin = Signal(word)                     # the bin before (b)'s pixel
        b_next = Signal(word)                    # and after it
        m.d.sync += [a_d.eq(d_in), a_counted.eq(counted), a_last.eq(last), a_y.eq(py),
                     b_d.eq(a_d), b_counted.eq(a_counted), b_last.eq(a_last),
                     b_bin.eq(Mux(b_counted & (b_d == a_d), b_next, add_port.data))]
        m.d.comb += [add_port.addr.eq(a_d), self.busy.eq(a_last | b_last),
                     b_next.count.eq(b_bin.count + 1)]
        if geometry:
            # A foot pixel lies within the road tolerance of the road, a head pixel at least
            # the object height above it (docs/model.md §3.1); the counts saturate.
            b_foot, b_head = Signal(), Signal()
            m.d.comb += [road_port.addr.eq(a_d), head_port.addr.eq(a_d)]
            m.d.sync += [b_foot.eq(a_y >= road_port.data), b_head.eq(a_y <= head_port.data)]
            for name, flag in (("feet", b_foot), ("heads", b_head)):
                held = b_bin[name]
                m.d.comb += b_next[name].eq(
                    Mux(flag & (held != SUPPORT_MAX), held + 1, held))

        # --- after the frame ----------------------------------------------------------------
        # The scan is a pipeline of three stages: (0) the addresses j, d = j + w and
        # far = j + 2w + 1, counting down, into synchronous read ports; (1) the running sum
        # Hw[d] = Hw[d + 1] + H[j] − H[far] and the key (Hw[d], H[d]); (2) the peak rule on
        # the last three keys, for the candidate d + 1 of the key before. What stage 2 tests
        # besides the newest key is prepared in registers a stage earlier (the timing path).
        scan_add, scan_sub, scan_key = (bins.read_port() for _ in range(3))
        # (The scan stops when the candidate reaches min_disparity >= 0: d1 >= -2, d0 >= -3.)
        j = Signal(range(-w - 3, dmax + 2))      # stage 0: the bin added
        d0 = Signal(range(-w - 3, dmax + w + 2))  # j + w
        far = Signal(range(-3, dmax + 2 * w + 2))  # j + 2w + 1
        add_ok = Signal()                        # stage 1: which of the reads are in 0 … Dmax
        sub_ok = Signal()
        key_ok = Signal()
        d1 = Signal(range(-2, dmax + w + 2))     # stage 1's d
        candidate = Signal(range(0, dmax + w + 4))  # stage 2: d + 1 of keys[0]
        candidate_ok = Signal()                  # min_disparity <= candidate <= Dmax
        scan_over = Signal()                     # candidate <= min_disparity
        probe_start = Signal(range(dmax + 1))    # min(candidate + w, Dmax)
        probe_end = Signal(range(dmax + 1))      # max(candidate − w, min_disparity)
        strong = Signal()                        # keys[1].hw > threshold
        rising = Signal()                        # keys[1] > key(d + 2)
        running_sum = Signal(count_shape)
        key = data.StructLayout({"h": count_shape, "hw": count_shape})  # compared as {Hw, H}
        keys = [Signal(key, name=f"key_{k}") for k in range(2)]        # key(d), key(d + 1)
        peak = Signal(range(dmax + 1))
        peak_count = Signal(count_shape)
        found = Signal()
        best = Signal(range(dmax + 1))
        best_count = Signal(count_shape)
        looked_at = Signal(range(-w - 1, dmax + 1))  # the bin read in the cycle before
        looking = Signal()                       # (`looked_at` is one)
        at_high = Signal()                       # looked_at == high, and
        at_low = Signal()                        # looked_at <= low, from `d0` (timing)
        high = Signal(range(dmax + 1))           # from this one
        low = Signal(range(dmax + 1))            # down to this one
        readout = Signal(range(dmax + 2))
        # Each read port's address is one register in every state, so that no multiplexer
        # stands between the state and the bins (193 of them in LUT RAM with half disparities:
        # the read is the longest path): scan_add reads `j` (the bin added while scanning,
        # the bin read out after), scan_sub `far`, scan_key `d0` (the key while scanning, the
        # bin probed while locating).
        m.d.comb += [scan_add.addr.eq(j), scan_sub.addr.eq(far), scan_key.addr.eq(d0)]
        # With the geometry check the foot and head pixels of the window are summed as Hw is.
        upright = [Signal(), Signal()]           # stage 1's bin stands; the candidate's
        support_shape = range(SUPPORT_MAX * (2 * w + 1) + 1)
        support_sums = {name: Signal(support_shape, name=f"{name}_sum")
                        for name in (("feet", "heads") if geometry else ())}

        bin_out = Signal()                       # read-out: scan_add is reading a bin
        bin_out_first = Signal()
        m.d.sync += [self.done.eq(0), bin_out.eq(0), self.histogram.valid.eq(bin_out),
                     self.histogram.payload.first.eq(bin_out_first)]
        with m.If(bin_out):
            m.d.sync += [self.histogram.payload[name].eq(scan_add.data[name])
                         for name in histogram_fields(c)]
        with m.FSM():
            with m.State("CLEAR"):
                # After a reset the bins may hold part of a frame (memories keep their
                # contents): they are cleared first, one a cycle.
                m.d.comb += [self.clearing.eq(1),
                             write.addr.eq(readout), write.data.eq(0), write.en.eq(1)]
                m.d.sync += readout.eq(readout + 1)
                with m.If(readout == dmax):
                    m.next = "COUNT"

            with m.State("COUNT"):
                m.d.comb += [write.addr.eq(b_d), write.data.eq(b_next),
                             write.en.eq(b_counted)]
                with m.If(b_last):
                    # Stages 1 and 2 start empty: keys of 0 at d above Dmax + w.
                    m.d.sync += [j.eq(dmax), d0.eq(dmax + w), far.eq(dmax + 2 * w + 1),
                                 add_ok.eq(0), sub_ok.eq(0), key_ok.eq(0),
                                 d1.eq(dmax + w + 1), candidate.eq(dmax + w + 3),
                                 candidate_ok.eq(0), scan_over.eq(0), strong.eq(0),
                                 rising.eq(0),
                                 running_sum.eq(0), found.eq(0),
                                 *[k.eq(0) for k in keys],
                                 *([u.eq(0) for u in upright] if geometry else []),
                                 *[total.eq(0) for total in support_sums.values()]]
                    m.next = "SCAN"

            with m.State("SCAN"):
                m.d.comb += self.busy.eq(1)
                # The next candidate is d1 + 1; its tests compare d1 with constants.
                m.d.sync += [j.eq(j - 1), d0.eq(d0 - 1), far.eq(far - 1), d1.eq(d0),
                             candidate.eq(d1 + 1),
                             candidate_ok.eq((d1 >= dmin - 1) & (d1 <= dmax - 1)),
                             scan_over.eq(d1 <= dmin - 1),
                             probe_start.eq(Mux(d1 >= dmax - w, dmax, d1 + 1 + w)),
                             probe_end.eq(Mux(d1 <= dmin + w - 2, dmin, d1 + 1 - w)),
                             strong.eq(keys[0].hw > c.histogram_threshold),
                             rising.eq(keys[0].as_value() > keys[1].as_value()),
                             add_ok.eq((j >= 0) & (j <= dmax)), sub_ok.eq(far <= dmax),
                             key_ok.eq((d0 >= 0) & (d0 <= dmax))]
                def window_sum(total, name):
                    # The running sum over d − w … d + w: the bin entering added, the bin
                    # leaving subtracted (reads outside 0 … Dmax count as 0).
                    now = Signal.like(total, name=f"{total.name}_now")
                    m.d.comb += now.eq(total + Mux(add_ok, scan_add.data[name], 0) -
                                       Mux(sub_ok, scan_sub.data[name], 0))
                    m.d.sync += total.eq(now)
                    return now

                hw = window_sum(running_sum, "count")
                here = Signal(key)           # key(d1): (0, 0) outside 0 … Dmax
                with m.If(key_ok):
                    m.d.comb += [here.hw.eq(hw), here.h.eq(scan_key.data.count)]
                m.d.sync += [keys[0].eq(here), keys[1].eq(keys[0])]
                if geometry:
                    # Stage 1's window stands on the road: enough foot pixels and enough head
                    # pixels (docs/model.md §3.1).
                    k = c.standing_pixels
                    m.d.sync += [
                        upright[0].eq(Cat(*[window_sum(total, name) >= k
                                            for name, total in support_sums.items()]).all()),
                        upright[1].eq(upright[0]),
                    ]
                else:
                    m.d.comb += upright[1].eq(1)
                # The peak rule at the candidate d + 1: key(d+1) > key(d+2), >= key(d).
                passes = (strong & rising & (keys[1].as_value() >= keys[0].as_value()) &
                          candidate_ok & upright[1])
                with m.If(passes):
                    m.d.sync += [found.eq(1), peak.eq(candidate), peak_count.eq(keys[1].hw),
                                 d0.eq(probe_start), high.eq(probe_start),
                                 low.eq(probe_end), best_count.eq(0), looking.eq(0)]
                    m.next = "LOCATE"
                with m.Elif(scan_over):
                    m.next = "RESULT"

            with m.State("LOCATE"):
                # `d0` is read (scan_key, synchronous); the bin read in the cycle before,
                # `looked_at`, is compared.
                m.d.comb += self.busy.eq(1)
                m.d.sync += [d0.eq(d0 - 1), looked_at.eq(d0), looking.eq(1),
                             at_high.eq(d0 == high), at_low.eq(d0 <= low)]
                with m.If(looking):
                    # Strictly greater replaces: on ties the first seen, the nearest, stays.
                    with m.If(at_high | (scan_key.data.count > best_count)):
                        m.d.sync += [best.eq(looked_at), best_count.eq(scan_key.data.count)]
                    with m.If(at_low):
                        m.next = "RESULT"

            with m.State("RESULT"):
                m.d.comb += [self.busy.eq(1), distance_port.addr.eq(best)]
                m.d.sync += [
                    self.result.nearest_disparity.eq(Mux(found, best, 0)),
                    self.result.found.eq(found),
                    self.result.peak_count.eq(Mux(found, peak_count, 0)),
                    self.result.distance_cm.eq(Mux(found, distance_port.data, 0)),
                    self.done.eq(1),
                    readout.eq(0),
                    j.eq(0),
                    d0.eq(0),
                ]
                m.next = "READOUT"

            with m.State("READOUT"):
                # Each bin is read (scan_add, synchronous) and cleared in the same cycle; its
                # count leaves on `histogram` two cycles later.
                m.d.comb += [self.busy.eq(1),
                             write.addr.eq(readout), write.data.eq(0), write.en.eq(1)]
                m.d.sync += [bin_out.eq(1), bin_out_first.eq(readout == 0),
                             readout.eq(readout + 1), j.eq(j + 1), d0.eq(d0 + 1)]
                with m.If(readout == dmax):
                    m.next = "COUNT"
        return m
