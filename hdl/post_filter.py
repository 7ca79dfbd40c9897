"""Post filtering: histogram of D, ±w window, threshold, nearest peak, distance (§4.1, fig. 2)."""

from types import SimpleNamespace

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
           "max_cycles_to_done", "readout_cycles", "max_busy_cycles"]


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


def readout_cycles(config):
    """:attr:`PostFilter.readout_cycles` of ``config``: one bin a cycle."""
    return config.disparities


def max_busy_cycles(config):
    """:attr:`PostFilter.max_busy_cycles` of ``config``: the slowest result's cycles to
    ``done`` and the read-out, less the last pixel's cycle and the ``done`` register's (busy
    falls as the read-out's last bin is read)."""
    return max_cycles_to_done(config) + readout_cycles(config) - 2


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
    def max_busy_cycles(self):
        """Most cycles ``busy`` is high after a frame's last pixel (a peak near
        ``min_disparity``; with nothing found ``histogram_window + 2`` fewer)."""
        return max_busy_cycles(self._config)

    @property
    def readout_cycles(self):
        """Cycles of the histogram read-out after ``done``."""
        return readout_cycles(self._config)

    def elaborate(self, platform):
        m = Module()
        c = self._config
        ports = self._tables(m)
        count = self._count(m, ports)
        scan = self._scan_registers()
        # Each read port's address is one register in every state, so that no multiplexer
        # stands between the state and the bins (193 of them in LUT RAM with half disparities:
        # the read is the longest path): scan_add reads `j` (the bin added while scanning,
        # the bin read out after), scan_sub `far`, scan_key `d0` (the key while scanning, the
        # bin probed while locating).
        m.d.comb += [ports.scan_add.addr.eq(scan.j), ports.scan_sub.addr.eq(scan.far),
                     ports.scan_key.addr.eq(scan.d0)]
        bin_out = Signal()                       # read-out: scan_add is reading a bin
        bin_out_first = Signal()
        m.d.sync += [self.done.eq(0), bin_out.eq(0), self.histogram.valid.eq(bin_out),
                     self.histogram.payload.first.eq(bin_out_first)]
        with m.If(bin_out):
            m.d.sync += [self.histogram.payload[name].eq(ports.scan_add.data[name])
                         for name in histogram_fields(c)]
        # The bins' write port is stage (b) of the count in every state: a bin is cleared
        # by loading (b) with it, so the port's address and enable come from registers only
        # (the enable fans out to every LUT RAM of the bins: 193 with half disparities).
        write, dmax = ports.write, c.max_step
        m.d.comb += [write.addr.eq(count.d), write.data.eq(Mux(count.clear, 0, count.next)),
                     write.en.eq(count.counted | count.clear)]
        clear = [count.d.eq(scan.readout), count.counted.eq(0), count.clear.eq(1)]
        with m.FSM():
            with m.State("CLEAR"):
                # After a reset the bins may hold part of a frame (memories keep their
                # contents): they are cleared first, one a cycle (each written a cycle
                # after its `readout`, the last in the first cycle of COUNT).
                m.d.comb += self.clearing.eq(1)
                m.d.sync += [scan.readout.eq(scan.readout + 1), *clear]
                with m.If(scan.readout == dmax):
                    m.next = "COUNT"

            with m.State("COUNT"):
                with m.If(count.last):
                    self._start_scan(m, scan)
                    m.next = "SCAN"

            with m.State("SCAN"):
                m.d.comb += self.busy.eq(1)
                self._scan(m, ports, scan)

            with m.State("LOCATE"):
                m.d.comb += self.busy.eq(1)
                self._locate(m, ports, scan)

            with m.State("RESULT"):
                m.d.comb += [self.busy.eq(1), ports.distance.addr.eq(scan.best)]
                m.d.sync += [
                    self.result.nearest_disparity.eq(Mux(scan.found, scan.best, 0)),
                    self.result.found.eq(scan.found),
                    self.result.peak_count.eq(Mux(scan.found, scan.peak_count, 0)),
                    self.result.distance_cm.eq(Mux(scan.found, ports.distance.data, 0)),
                    self.done.eq(1),
                    scan.readout.eq(0),
                    scan.j.eq(0),
                    scan.d0.eq(0),
                ]
                m.next = "READOUT"

            with m.State("READOUT"):
                # Each bin is read (scan_add, synchronous) and cleared in the next cycle; its
                # count leaves on `histogram` two cycles later.
                m.d.comb += self.busy.eq(1)
                m.d.sync += [*clear, bin_out.eq(1), bin_out_first.eq(scan.readout == 0),
                             scan.readout.eq(scan.readout + 1), scan.j.eq(scan.j + 1),
                             scan.d0.eq(scan.d0 + 1)]
                with m.If(scan.readout == dmax):
                    m.next = "COUNT"
        return m

    def _tables(self, m):
        """The bins and the tables by bin, as submodules of ``m``; their ports."""
        c = self._config
        dmax = c.max_step
        word = bin_layout(c)
        ports = SimpleNamespace()
        # In LUT RAM (the block RAMs of the 25k are the frame stores'): the count's forwarding
        # is the transparency Yosys would otherwise map to a block RAM.
        m.submodules.bins = bins = memory.Memory(shape=word, depth=dmax + 1, init=[],
                                                 attrs={"ram_style": "distributed"})
        ports.add = bins.read_port(domain="comb")   # counting
        ports.write = bins.write_port()
        m.submodules.limits = limits = memory.Memory(
            shape=range(2 * c.width + 1), depth=dmax + 1,
            init=[int(v) for v in lateral_limit_table(c)])
        ports.limit = limits.read_port(domain="comb")
        m.submodules.distances = distances = memory.Memory(
            shape=DISTANCE_BITS, depth=dmax + 1, init=[int(v) for v in distance_table(c)])
        ports.distance = distances.read_port(domain="comb")
        if c.geometry_check:
            # The two row tables by bin are ROMs made logic (read in the counting stage (a)).
            table = {"rom_style": "logic"}
            m.submodules.road_rows = road_rows = memory.Memory(
                shape=range(c.height), depth=dmax + 1, init=[int(v) for v in road_row_table(c)],
                attrs=table)
            m.submodules.head_rows = head_rows = memory.Memory(
                shape=range(-1, c.height), depth=dmax + 1,
                init=[int(v) for v in head_row_table(c)], attrs=table)
            ports.road = road_rows.read_port(domain="comb")
            ports.head = head_rows.read_port(domain="comb")
        # The scan's three synchronous reads of the bins (created after the counting port, as
        # they always were: the order names them in the netlist).
        ports.scan_add, ports.scan_sub, ports.scan_key = (bins.read_port() for _ in range(3))
        return ports

    def _count(self, m, ports):
        """The counting stages, while the map streams in: returns stage (b)'s ``d``,
        ``counted``, ``last``, ``next`` (its bin after the pixel) and ``clear`` (it clears bin
        ``d`` instead: loaded by the states that clear), for the bins' write."""
        c = self._config
        width, height = c.width, c.height
        x0, y0, x1, y1 = c.roi_box
        word = bin_layout(c)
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
            ports.limit.addr.eq(d_in),
        ]
        inside = [px >= x0] if x0 > 0 else []       # (no always-true comparisons in the RTL)
        inside += [px < x1] if x1 < width else []
        inside += [py >= y0] if y0 > 0 else []
        inside += [py < y1] if y1 < height else []
        counted = Signal()
        m.d.comb += counted.eq(self.i.valid & self.i.payload.match &
                               (offset <= ports.limit.data) & Cat(1, *inside).all())
        # Two stages, so that no memory read feeds an adder that feeds a memory write: (a) the
        # pixel registered (and, with the geometry check, its row compared with its bin's two
        # row tables); (b) its bin read, and written back plus one at the end of the cycle.
        # The bin of (b) is forwarded when (a) holds the same bin (the memory has not been
        # written yet when (a) reads it).
        a_d = Signal.like(d_in)
        a_counted = Signal()
        a_last = Signal()
        a_y = Signal.like(y)
        b = SimpleNamespace(d=Signal.like(d_in, name="b_d"), counted=Signal(name="b_counted"),
                            last=Signal(name="b_last"), next=Signal(word, name="b_next"),
                            clear=Signal(name="b_clear"))
        b_bin = Signal(word)                     # the bin before (b)'s pixel
        m.d.sync += [a_d.eq(d_in), a_counted.eq(counted), a_last.eq(last), a_y.eq(py),
                     b.d.eq(a_d), b.counted.eq(a_counted), b.last.eq(a_last), b.clear.eq(0),
                     b_bin.eq(Mux((b.counted | b.clear) & (b.d == a_d),
                                  Mux(b.clear, 0, b.next), ports.add.data))]
        m.d.comb += [ports.add.addr.eq(a_d), self.busy.eq(a_last | b.last),
                     b.next.count.eq(b_bin.count + 1)]
        if c.geometry_check:
            # A foot pixel lies within the road tolerance of the road, a head pixel at least
            # the object height above it (docs/model.md §3.1); the counts saturate.
            b_foot, b_head = Signal(), Signal()
            m.d.comb += [ports.road.addr.eq(a_d), ports.head.addr.eq(a_d)]
            m.d.sync += [b_foot.eq(a_y >= ports.road.data), b_head.eq(a_y <= ports.head.data)]
            for name, flag in (("feet", b_foot), ("heads", b_head)):
                held = b_bin[name]
                m.d.comb += b.next[name].eq(
                    Mux(flag & (held != SUPPORT_MAX), held + 1, held))
        return b

    def _scan_registers(self):
        """The registers of the scan, the locate and the read-out."""
        # The scan is a pipeline of three stages: (0) the addresses j, d = j + w and
        # far = j + 2w + 1, counting down, into synchronous read ports; (1) the running sum
        # Hw[d] = Hw[d + 1] + H[j] − H[far] and the key (Hw[d], H[d]); (2) the peak rule on
        # the last three keys, for the candidate d + 1 of the key before. What stage 2 tests
        # besides the newest key is prepared in registers a stage earlier (the timing path).
        c = self._config
        dmax, w = c.max_step, c.histogram_window
        count_shape = range(c.width * c.height + 1)
        key = data.StructLayout({"h": count_shape, "hw": count_shape})  # compared as {Hw, H}
        s = SimpleNamespace(key=key)
        # (The scan stops when the candidate reaches min_disparity >= 0: d1 >= -2, d0 >= -3.)
        s.j = Signal(range(-w - 3, dmax + 2), name="j")         # stage 0: the bin added
        s.d0 = Signal(range(-w - 3, dmax + w + 2), name="d0")   # j + w
        s.far = Signal(range(-3, dmax + 2 * w + 2), name="far")  # j + 2w + 1
        s.add_ok = Signal(name="add_ok")         # stage 1: which of the reads are in 0 … Dmax
        s.sub_ok = Signal(name="sub_ok")
        s.key_ok = Signal(name="key_ok")
        s.d1 = Signal(range(-2, dmax + w + 2), name="d1")       # stage 1's d
        # Stage 2: the candidate, d + 1 of keys[0], and min_disparity <= candidate <= Dmax.
        s.candidate = Signal(range(0, dmax + w + 4), name="candidate")
        s.candidate_ok = Signal(name="candidate_ok")
        s.scan_over = Signal(name="scan_over")   # candidate <= min_disparity
        s.probe_start = Signal(range(dmax + 1), name="probe_start")  # min(candidate + w, Dmax)
        s.probe_end = Signal(range(dmax + 1), name="probe_end")  # max(candidate − w, dmin)
        s.strong = Signal(name="strong")         # keys[1].hw > threshold
        s.rising = Signal(name="rising")         # keys[1] > key(d + 2)
        s.running_sum = Signal(count_shape, name="running_sum")
        s.keys = [Signal(key, name=f"key_{k}") for k in range(2)]   # key(d), key(d + 1)
        s.peak = Signal(range(dmax + 1), name="peak")
        s.peak_count = Signal(count_shape, name="peak_count")
        s.found = Signal(name="found")
        s.best = Signal(range(dmax + 1), name="best")
        s.best_count = Signal(count_shape, name="best_count")
        # Locating: the bin read in the cycle before, and whether `looked_at` is one.
        s.looked_at = Signal(range(-w - 1, dmax + 1), name="looked_at")
        s.looking = Signal(name="looking")
        s.at_high = Signal(name="at_high")       # looked_at == high, and
        s.at_low = Signal(name="at_low")         # looked_at <= low, from `d0` (timing)
        s.high = Signal(range(dmax + 1), name="high")   # from this one
        s.low = Signal(range(dmax + 1), name="low")     # down to this one
        s.readout = Signal(range(dmax + 2), name="readout")
        # With the geometry check the foot and head pixels of the window are summed as Hw is.
        # upright: the candidate's window stands.
        s.upright = Signal(name="upright")
        support_shape = range(SUPPORT_MAX * (2 * w + 1) + 1)
        s.support_sums = {name: Signal(support_shape, name=f"{name}_sum")
                          for name in (("feet", "heads") if c.geometry_check else ())}
        return s

    def _start_scan(self, m, s):
        """At a frame's last pixel: stages 1 and 2 start empty, keys of 0 at d above
        Dmax + w."""
        c = self._config
        dmax, w = c.max_step, c.histogram_window
        m.d.sync += [s.j.eq(dmax), s.d0.eq(dmax + w), s.far.eq(dmax + 2 * w + 1),
                     s.add_ok.eq(0), s.sub_ok.eq(0), s.key_ok.eq(0),
                     s.d1.eq(dmax + w + 1), s.candidate.eq(dmax + w + 3),
                     s.candidate_ok.eq(0), s.scan_over.eq(0), s.strong.eq(0),
                     s.rising.eq(0),
                     s.running_sum.eq(0), s.found.eq(0),
                     *[k.eq(0) for k in s.keys],
                     *([s.upright.eq(0)] if c.geometry_check else []),
                     *[total.eq(0) for total in s.support_sums.values()]]

    def _scan(self, m, ports, s):
        """One cycle of the scan, from Dmax down: on to LOCATE at the nearest peak, or to
        RESULT past min_disparity."""
        c = self._config
        dmax, dmin, w = c.max_step, c.min_step, c.histogram_window
        # The next candidate is d1 + 1; its tests compare d1 with constants.
        m.d.sync += [s.j.eq(s.j - 1), s.d0.eq(s.d0 - 1), s.far.eq(s.far - 1), s.d1.eq(s.d0),
                     s.candidate.eq(s.d1 + 1),
                     s.candidate_ok.eq((s.d1 >= dmin - 1) & (s.d1 <= dmax - 1)),
                     s.scan_over.eq(s.d1 <= dmin - 1),
                     s.probe_start.eq(Mux(s.d1 >= dmax - w, dmax, s.d1 + 1 + w)),
                     s.probe_end.eq(Mux(s.d1 <= dmin + w - 2, dmin, s.d1 + 1 - w)),
                     s.strong.eq(s.keys[0].hw > c.histogram_threshold),
                     s.rising.eq(s.keys[0].as_value() > s.keys[1].as_value()),
                     s.add_ok.eq((s.j >= 0) & (s.j <= dmax)), s.sub_ok.eq(s.far <= dmax),
                     s.key_ok.eq((s.d0 >= 0) & (s.d0 <= dmax))]

        def window_sum(total, name):
            # The running sum over d − w … d + w: the bin entering added, the bin leaving
            # subtracted (reads outside 0 … Dmax count as 0).
            now = Signal.like(total, name=f"{total.name}_now")
            m.d.comb += now.eq(total + Mux(s.add_ok, ports.scan_add.data[name], 0) -
                               Mux(s.sub_ok, ports.scan_sub.data[name], 0))
            m.d.sync += total.eq(now)
            return now

        hw = window_sum(s.running_sum, "count")
        here = Signal(s.key)             # key(d1): (0, 0) outside 0 … Dmax
        with m.If(s.key_ok):
            m.d.comb += [here.hw.eq(hw), here.h.eq(ports.scan_key.data.count)]
        m.d.sync += [s.keys[0].eq(here), s.keys[1].eq(s.keys[0])]
        if c.geometry_check:
            # Stage 1's window stands on the road: enough foot pixels and enough head pixels
            # (docs/model.md §3.1).
            # The comparison reads the registered sums, stage 1's window a cycle back, which is
            # the candidate's when `upright` is used: no adder in front of the comparators.
            k = c.standing_pixels
            for name, total in s.support_sums.items():
                window_sum(total, name)
            m.d.sync += s.upright.eq(Cat(*[total >= k for total in s.support_sums.values()]).all())
        else:
            m.d.comb += s.upright.eq(1)
        # The peak rule at the candidate d + 1: key(d+1) > key(d+2), >= key(d).
        passes = (s.strong & s.rising & (s.keys[1].as_value() >= s.keys[0].as_value()) &
                  s.candidate_ok & s.upright)
        with m.If(passes):
            m.d.sync += [s.found.eq(1), s.peak.eq(s.candidate), s.peak_count.eq(s.keys[1].hw),
                         s.d0.eq(s.probe_start), s.high.eq(s.probe_start),
                         s.low.eq(s.probe_end), s.best_count.eq(0), s.looking.eq(0)]
            m.next = "LOCATE"
        with m.Elif(s.scan_over):
            m.next = "RESULT"

    def _locate(self, m, ports, s):
        """One cycle of the locate, from the window's top down: on to RESULT at its bottom."""
        # `d0` is read (scan_key, synchronous); the bin read in the cycle before, `looked_at`,
        # is compared.
        m.d.sync += [s.d0.eq(s.d0 - 1), s.looked_at.eq(s.d0), s.looking.eq(1),
                     s.at_high.eq(s.d0 == s.high), s.at_low.eq(s.d0 <= s.low)]
        with m.If(s.looking):
            # Strictly greater replaces: on ties the first seen, the nearest, stays.
            with m.If(s.at_high | (ports.scan_key.data.count > s.best_count)):
                m.d.sync += [s.best.eq(s.looked_at), s.best_count.eq(ports.scan_key.data.count)]
            with m.If(s.at_low):
                m.next = "RESULT"
