"""Stereo matching: feature storage, centre widening, the AND3 gates, D / V / M (§4.3, figure 1)."""

from amaranth.hdl import Cat, Module, Mux, Signal
from amaranth.lib import data, memory, stream, wiring
from amaranth.lib.wiring import In, Out

from .config import require_config
from .frame_store import FrameStore
from .memories import NO_COLLISIONS, read_value
from .raster import EDGE_LAYOUT, input_layout, raster_signature

__all__ = ["Matcher", "match_layout", "column_top_step", "column_disparities",
           "matching_cycles_per_group", "group_schedule", "cycles_per_frame"]

#: Frame numbers wrap at this many bits.
FRAME_BITS = 8

# The matcher's memories never read a word in the cycle it is written (a group is read only
# once all its writes are in, a bank only once full, and written only once read out): no
# read-before-write emulation (`NO_COLLISIONS`, see `hdl/memories.py`), hence the explicit
# data registers of their asynchronous read ports.

#: One flag per camera.
CAMERA_FLAGS = data.StructLayout({"left": 1, "center": 1, "right": 1})


def match_layout(config):
    """Payload of the D / V / M map stream: ``disparity``, ``match`` (V), ``multi`` (M), ``first``.

    ``disparity`` (a disparity step, see :attr:`StereoConfig.steps_per_pixel`) is meaningful
    where ``match`` is set (the model writes −1 elsewhere).
    """
    return data.StructLayout({
        "disparity": range(config.disparities),
        "match": 1,
        "multi": 1,
        "first": 1,
    })


def column_top_step(config, x):
    """The largest disparity step column ``x`` is matched at: the largest ``s <= max_step``
    whose offsets (``model.side_offsets``: ``a = ⌊s/k⌋``, ``b = ⌈s/k⌉`` for ``k`` steps per
    pixel) keep ``x − a`` and ``x + b`` in the row: ``min(k·x + k − 1, k·(W−1−x), max_step)``,
    ``min(x, W−1−x, Dmax)`` in the paper's rule."""
    k = config.steps_per_pixel
    return min(k * x + k - 1, k * (config.width - 1 - x), config.max_step)


def column_disparities(config, x):
    """How many disparity steps column ``x`` is matched at: ``0 … column_top_step(x)``."""
    return column_top_step(config, x) + 1


def matching_cycles_per_group(config):
    """``S = Σ_x ceil(n(x) / P)``: cycles of matching per row group (:class:`Matcher`)."""
    p = config.parallel_disparities
    return sum(-(-column_disparities(config, x) // p) for x in range(config.width))


def group_schedule(config, arrivals):
    """Cycles from the first cycle of matching to a frame's last output (inclusive), for row
    groups that can be matched from ``arrivals[g]`` cycles on (``o`` always ready).

    The matcher's rules, cycle for cycle: group ``g``'s matching (``S`` cycles) starts once it
    has arrived, group ``g − 1``'s matching is through, and the result bank it shares with
    group ``g − 2`` has been read out (the cycle after that group's last read); a bank is full
    six cycles after the last matching cycle of its group (stages A, B, B2, B3, C, D); its ``R``
    pixels are read one a cycle once it is full and the group before has been read; the last
    read leaves ``o`` three cycles later (the bank's read, word and output registers). When
    ``S`` and ``R`` differ by six or more this is ``S + (G − 1) · max(S, R) + R + 9`` for groups
    all there (:func:`cycles_per_frame`); closer, the banks hold the matching back (found by
    fuzzing).
    """
    s = matching_cycles_per_group(config)
    r = config.lanes * config.width
    match_start, read_end = [], []
    for g, arrival in enumerate(arrivals):
        start = arrival
        if g >= 1:
            start = max(start, match_start[g - 1] + s)
        if g >= 2:
            start = max(start, read_end[g - 2] + 1)
        match_start.append(start)
        read = start + s + 6                        # the bank is full
        if g >= 1:
            read = max(read, read_end[g - 1] + 1)
        read_end.append(read + r - 1)
    return read_end[-1] + 3 + 1 - arrivals[0]


def cycles_per_frame(config):
    """:attr:`Matcher.cycles_per_frame`: :func:`group_schedule` with every group there."""
    return group_schedule(config, [0] * (config.height // config.lanes))


def _first_hit(hits, disparities):
    """``(any, at least two, the disparity of the first hit)`` of a block's gate outputs, as
    trees of depth log2(P) (chains of P would not fit a clock cycle at P = 8 or 16)."""
    if len(hits) == 1:
        return hits[0], 0, disparities[0]
    half = len(hits) // 2
    any_a, two_a, first_a = _first_hit(hits[:half], disparities[:half])
    any_b, two_b, first_b = _first_hit(hits[half:], disparities[half:])
    return any_a | any_b, two_a | two_b | (any_a & any_b), Mux(any_a, first_a, first_b)


class Matcher(wiring.Component):
    """Dual matching of three cameras' segment maps with three-input AND gates (§4.3).

    For every pixel and every disparity ``d = 0 … Dmax`` with ``d ≤ x ≤ W−1−d``:
    ``hit_d(y, x) = OR over polarity of R(y, x−d) & C'(y, x) & L(y, x+d)``, ``C'`` the centre's
    segments widened to three pixels. ``D`` is the largest ``d`` that hit, ``V`` that one did,
    ``M`` that more than one did: :func:`trinocular.sim.model.match`.

    **Storage.** Each camera's segment stream is written into a frame store of
    ``H/lanes × W`` words of ``lanes`` rows × 2 polarities (the centre's widened on the way in),
    ``2 · W · H`` bits per camera. A frame is taken only whole, and only when the matcher is
    idle (``ready``): the next frame to start, on all three cameras. A frame starts with the
    first camera's ``first`` and the other two must follow within ``max_camera_skew`` cycles;
    if one does not (it is late, or lost the frame), or one starts twice meanwhile, the
    cameras are out of step (``skew``) and that frame is not taken, so frames are never
    mixed. Frames are numbered by these starts. With ``overlap_frames`` the next frame is
    taken as soon as the one in flight is being matched: each camera's store begins it as
    that camera ends the frame before, and its writes go only to the row groups the matching
    of the older frame is through with; a store that would write another drops the newer
    frame whole (all three stop taking it), so a frame is never matched against a
    half-overwritten one.

    **Faults.** A camera that cuts a frame short (its next ``first`` comes early) or sends
    pixels after its end (``stray`` while the frame's last pixel is still to come) spoils
    it. A spoilt frame still being taken is given up; one already taken is matched to the
    end (the missing rows are whatever an older frame left) and leaves ``o`` whole, with
    ``fault`` high, so that the map stream always holds whole frames.

    With ``half_disparities`` the disparities are steps of half a pixel, ``2 · Dmax + 1`` of
    them: step ``s`` reads ``R(x − ⌊s/2⌋)`` and ``L(x + ⌈s/2⌉)``; the schedule, the gates and
    the registers are the same, over twice as many steps.

    Each of the ``P`` disparities of a cycle reads the left and the right store through a port
    of its own, and a block RAM has two: synthesis replicates those two stores ``P`` times (at
    256 × 256, 8 ECP5 block RAMs per copy).

    **Schedule.** Row group by row group (``lanes`` rows, 2 · ``lanes`` AND3 gates per
    disparity), as soon as all three cameras have delivered the group; within a group, column
    by column ``x = 0 … W−1``; within a column, disparities from the largest valid one down,
    ``parallel_disparities`` (``P``) of them per cycle. The descending order makes a pixel's
    first hit its final ``D``. Cycles of matching per group::

        S = Σ_x ceil(n(x) / P),   n(x) = min(x, W−1−x, Dmax) + 1     (column_disparities)

    which for ``P = 1`` is ``Σ_d (W − 2d)``; per frame ``(H / lanes) · S``: 496 640 for the
    paper's 256 × 256, Dmax 96, 8 lanes (:attr:`matching_cycles_per_frame`). A group's results
    go to one of two banks of ``W`` words × ``lanes`` pixels of D / V / M, from which they leave
    in raster order while the next group is matched, one pixel per cycle when ``o`` is ready.
    With the features already stored and ``o`` always ready, a frame takes
    :attr:`cycles_per_frame` cycles from the start of matching to its last output.

    Parameters
    ----------
    config : StereoConfig
        Size, ``max_disparity``, ``half_disparities``, ``lanes``, ``parallel_disparities``.

    Members
    -------
    left, center, right : In(raster stream of :data:`~trinocular.hdl.raster.EDGE_LAYOUT`)
        Each camera's segment bits, one element per pixel, ``first`` on pixel ``(0, 0)``
        (what :class:`~trinocular.hdl.feature_extractor.FeatureExtractor` sends). Always ready.
    o : Out(stream of :func:`match_layout`)
        D / V / M of every pixel of each frame taken, in raster order; back-pressure allowed.
    ready : Out(1)
        The matcher will take the next frame that starts (it is idle, or with
        ``overlap_frames`` the frame in flight is being matched).
    frame : Out(8)
        Number of the frame taken (or being taken); with ``overlap_frames``, of the frame whose
        map is on ``o`` (or was last). Frame starts count from 1 after reset, modulo 256.
    busy : Out(1)
        A cycle of matching: the AND gates evaluate ``lanes`` rows at ``P`` disparities.
    hold : In(1)
        Do not take a new frame (the post filter is still busy with the last one); ignored
        with ``overlap_frames``.
    idle : Out(1)
        No frame is in flight: every frame taken has left ``o`` completely.
    stray : In(:data:`CAMERA_FLAGS`)
        A camera sent pixels outside any frame
        (:attr:`~trinocular.hdl.feature_extractor.FeatureExtractor.stray`).
    fault : Out(1)
        The frame whose pixels are on ``o`` is spoilt (final by its last pixel).
    skew : Out(1)
        The cameras are out of step: a frame started on some but not all three (one cycle).
    new_frame : Out(1)
        A frame starts on the cameras (the first of its three ``first`` pixels).
    started : Out(8)
        Frames started since reset (the number of the newest), modulo 256.

    Raises
    ------
    TypeError
        ``config`` is not a :class:`StereoConfig`.
    """

    def __init__(self, config):
        self._config = require_config(config)
        segments = In(raster_signature(input_layout(EDGE_LAYOUT)))
        super().__init__({
            "left": segments,
            "center": segments,
            "right": segments,
            "o": Out(stream.Signature(match_layout(config))),
            "ready": Out(1),
            "frame": Out(FRAME_BITS),
            "busy": Out(1),
            "hold": In(1),
            "idle": Out(1),
            "stray": In(CAMERA_FLAGS),
            "fault": Out(1),
            "skew": Out(1),
            "new_frame": Out(1),
            "started": Out(FRAME_BITS),
        })

    @property
    def config(self):
        return self._config

    @property
    def groups(self):
        """Row groups per frame, ``H / lanes``."""
        return self._config.height // self._config.lanes

    @property
    def matching_cycles_per_group(self):
        """``S = Σ_x ceil(n(x) / P)``: cycles of matching per row group."""
        return matching_cycles_per_group(self._config)

    @property
    def matching_cycles_per_frame(self):
        """``(H / lanes) · S``: cycles of matching per frame (``busy`` high)."""
        return self.groups * self.matching_cycles_per_group

    @property
    def cycles_per_frame(self):
        """Cycles from the first cycle of matching to the frame's last output.

        With the features stored and ``o`` always ready: each group is matched in ``S`` cycles
        and leaves in ``R = lanes · W``; a group's matching waits for the bank of the group two
        before it to be emptied (:func:`group_schedule`), so the frame takes
        ``S + (G − 1) · max(S, R) + R + 9`` when ``|S − R| >= 6`` (one cycle each for the read
        addresses, the frame stores' read and the three registers after it, the column's write
        into its bank, the bank read, the word register and the output register), a few cycles
        more per group when closer.
        """
        return cycles_per_frame(self._config)

    @property
    def memory_bits(self):
        """Bits of memory: three frame stores and two result banks."""
        c = self._config
        bits = c.max_step.bit_length() + 2
        return 3 * 2 * c.width * c.height + 2 * c.width * c.lanes * bits

    def elaborate(self, platform):
        m = Module()
        c = self._config
        width, lanes, p, top_step = c.width, c.lanes, c.parallel_disparities, c.max_step
        spp = c.steps_per_pixel        # disparity steps per pixel
        groups = self.groups
        layout = match_layout(c)
        d_shape = layout["disparity"].shape

        stores = {
            "left": FrameStore(c, widen=False, read_ports=p, gated=c.overlap_frames),
            "center": FrameStore(c, widen=True, read_ports=1, gated=c.overlap_frames),
            "right": FrameStore(c, widen=False, read_ports=p, gated=c.overlap_frames),
        }
        # The segment streams (and `stray`) are registered on the way in, so that the frame
        # control below starts from flip-flops, not from the feature extractors' logic.
        for name, store in stores.items():
            m.submodules[f"{name}_store"] = store
            port = getattr(self, name)
            m.d.sync += [
                store.i.valid.eq(port.valid),
                store.i.payload.eq(port.payload),
                store.stray.eq(self.stray[name]),
            ]

        # --- taking a frame: all three cameras take the frame numbered `target` ------------
        overlap = c.overlap_frames
        in_flight = Signal(range(3))   # frames taken whose map has not left completely
        to_match = Signal(range(3))    # frames taken whose matching has not started
        idle = Signal()                # no frame taken, or the last one has left completely
        m.d.comb += [idle.eq(in_flight == 0), self.idle.eq(idle)]
        armed = Signal()               # the next frame that starts is taken
        dropped = Signal()             # a frame being taken is given up (overlap_frames)
        taking = Signal()              # ... or the matcher is ready
        target = Signal(FRAME_BITS)    # number of the frame being taken (or last taken)
        taken = {name: Signal(name=f"taken_{name}") for name in stores}
        took = Signal()                # all three have taken the frame: it is in flight
        m.d.comb += took.eq(armed & taken["left"] & taken["center"] & taken["right"])
        ports = [store.i for store in stores.values()]

        # --- frame starts: the three cameras' `first`s, gathered -----------------------------
        # A frame starts with the first camera's `first`; the other two must start theirs
        # within `max_camera_skew` cycles. If one does not (it is late, or has lost a frame),
        # or a camera starts twice first (its frame was shorter than that), the cameras are out
        # of step: `skew` is high, and a frame being taken is given up. Frames are numbered by
        # these starts, so a camera that misses one never shifts the others' numbering.
        max_skew = c.max_camera_skew
        firsts = Signal(3)             # the cameras that start a frame in this cycle
        m.d.comb += firsts.eq(Cat(*[port.valid & port.payload.first for port in ports]))
        gathering = Signal()           # a frame has started on some cameras, not yet all
        members = Signal(3)            # ... on these
        window = Signal(range(max_skew + 1))   # cycles left for the others to start in
        for_take = Signal()            # the frame gathering is the one being taken
        number = Signal(FRAME_BITS)    # of the newest frame started (from 1)
        again = Signal()               # a camera starts again while gathering
        opens = Signal()               # a new frame starts
        joined = Signal(3)
        expired = Signal()
        m.d.comb += [
            again.eq(gathering & (firsts & members).any()),
            opens.eq(firsts.any() & (~gathering | again)),
            joined.eq(Mux(opens, firsts, members | firsts)),
            expired.eq(gathering & ~opens & (window == 0)),
            *[store.end.eq(expired & ~members[k]) for k, store in enumerate(stores.values())],
            self.skew.eq(again | expired),
            self.new_frame.eq(opens),
            self.started.eq(number),
        ]
        with m.If(opens):
            m.d.sync += [number.eq(number + 1), window.eq(max_skew), for_take.eq(taking)]
            with m.If(taking):
                m.d.sync += target.eq(number + 1)
        with m.Elif(window != 0):
            m.d.sync += window.eq(window - 1)
        m.d.sync += [gathering.eq((opens | gathering) & ~joined.all() & ~expired),
                     members.eq(joined)]

        # The group being matched; `groups` once the frame's last block has gone (and after
        # reset), so that `go` needs no test of `running`.
        group = Signal(range(groups + 1), init=groups)
        # Matching the frame taken: from `start` to the cycle its last block goes (`go` at the
        # frame's end, registered as `ended`), so that no flip-flop's reset hangs on `go`.
        running = Signal()
        was_running = Signal()
        ended = Signal()
        m.d.comb += running.eq(was_running & ~ended)
        # With overlap_frames, `behind[camera]`: that camera's store has begun a frame newer
        # than the one being matched, so (frames being whole) it holds all of the older
        # one's groups whatever its count says; `fresh[camera]`: and is still taking it.
        behind = {name: Signal(name=f"behind_{name}") for name in stores}
        fresh = {name: Signal(name=f"fresh_{name}") for name in stores}
        newer = Cat(*behind.values()).any()

        # Groups of the frame being matched delivered by all three cameras, registered (a
        # cycle late is only cautious). `behind` counts only while that frame is matched: in
        # the cycle matching starts the frame matched becomes the one the stores are taking,
        # and the next cycle's `go` must see its own count (else its group 0 would be
        # read in that cycle, whether or not it has arrived).
        available = Signal(range(groups + 1))
        gl, gc, gr = (Mux(behind[n] & running, groups, stores[n].delivered) if overlap
                      else stores[n].delivered
                      for n in ("left", "center", "right"))
        m.d.sync += available.eq(Mux(gl < gc, Mux(gl < gr, gl, gr), Mux(gc < gr, gc, gr)))
        if overlap:
            # The next frame may be taken once the one in flight is being matched (or is
            # through matching); its cameras take it as each ends the one before.
            m.d.comb += self.ready.eq(idle | ((in_flight == 1) & (to_match == 0) &
                                              (~running | ~newer)))
        else:
            m.d.comb += self.ready.eq(idle & ~self.hold)
        # The frame to take: the next one that starts once the matcher is ready (or the one
        # starting in that very cycle); each camera's store captures it from its `first`.
        with m.If(self.ready & ~armed):
            m.d.sync += armed.eq(1)
        given_up = Signal()
        # Not in the cycle all three have taken a frame (a camera starting again then begins
        # another). A capture for a frame given up in the same cycle is aborted (below), so
        # that `given_up` is off the path to the stores' write enables.
        m.d.comb += taking.eq((armed | self.ready) & ~took)
        in_take = Signal()             # a `first` in this cycle belongs to the frame taken
        m.d.comb += in_take.eq(Mux(opens, taking, gathering & for_take))
        for k, (name, store) in enumerate(stores.items()):
            m.d.comb += store.capture.eq(firsts[k] & in_take)
            with m.If(store.capture):
                m.d.sync += taken[name].eq(1)
                if overlap:
                    m.d.sync += [behind[name].eq(~idle), fresh[name].eq(~idle)]
        # A frame being taken is given up when the cameras are out of step, or when one of
        # them cuts it short (or runs it long) before the others have begun it.
        # A store's frame spoilt after all three took it is the newest frame in flight.
        being_taken = {name: taken[name] & ~took for name in stores}
        late_spoilt = Signal()
        m.d.comb += [
            given_up.eq((self.skew & for_take) |
                        Cat(*[store.spoilt & being_taken[name]
                              for name, store in stores.items()]).any()),
            late_spoilt.eq(Cat(*[store.spoilt & ~being_taken[name]
                                 for name, store in stores.items()]).any()),
        ]
        with m.If(given_up & ~opens):
            m.d.sync += for_take.eq(0)
        for name, store in stores.items():
            # A camera starting again begins the next frame, which is taken if the matcher
            # is taking; every other capture of the frame given up is aborted.
            renewed = store.capture & opens
            with m.If(given_up):
                m.d.sync += taken[name].eq(renewed)
                if overlap:
                    m.d.sync += fresh[name].eq(renewed & ~idle)
            abort = given_up & (taken[name] | store.capture) & ~renewed
            if overlap:
                abort |= dropped & (fresh[name] | store.capture)
            m.d.comb += store.abort.eq(abort)
        start = Signal()               # matching of the next frame starts
        # Not a frame being dropped (one blocked in the cycle the older one's matching ended),
        # nor while blocks of the frame before are still in stages A-D: its last group's bank
        # is marked full only when its last block is written, and the next frame's first
        # group goes to the same bank when H / lanes is odd (found by a review, at P = 2).
        a_valid = Signal()
        b_valid = Signal()
        b2_valid = Signal()
        b3_valid = Signal()
        c_valid = Signal()
        d_valid = Signal()
        m.d.comb += start.eq(~running & ~a_valid & ~b_valid & ~b2_valid & ~b3_valid & ~c_valid &
                             ~d_valid &
                             ((to_match != 0) | took) & ~dropped)
        finished = Signal()            # the last pixel of a frame has left `o`
        gone = Signal()                # ... after all three had taken it
        m.d.comb += gone.eq(dropped & ((to_match != 0) | took))
        m.d.sync += [
            in_flight.eq(in_flight + took - finished - gone),
            to_match.eq(to_match + took - start - gone),
        ]
        with m.If(took):
            m.d.sync += [armed.eq(0), *[t.eq(0) for t in taken.values()]]

        # The numbers of the frames in flight: taken (`pending`), matched, on `o`.
        pending_number = Signal(FRAME_BITS)
        matching_number = Signal(FRAME_BITS)
        out_number = Signal(FRAME_BITS)
        with m.If(took):
            m.d.sync += pending_number.eq(target)
        with m.If(start):
            m.d.sync += matching_number.eq(Mux(to_match != 0, pending_number, target))
        m.d.comb += self.frame.eq(out_number if overlap else target)

        # Which frames in flight are spoilt, oldest first (the one on `o` is the oldest).
        spoilt = [Signal(name=f"spoilt_{k}") for k in range(2)]
        newest = Signal(range(2))      # index of the newest frame in flight after `took`
        m.d.comb += newest.eq(Mux(took, in_flight, in_flight - 1))
        updated = [Mux(took & (in_flight == k), 0, flag) | (late_spoilt & (newest == k))
                   for k, flag in enumerate(spoilt)]
        with m.If(finished):
            m.d.sync += [spoilt[0].eq(updated[1]), spoilt[1].eq(0)]
        with m.Else():
            m.d.sync += [flag.eq(value) for flag, value in zip(spoilt, updated)]
        m.d.comb += self.fault.eq(spoilt[0])

        if overlap:
            # A newer frame's writes go only to the groups the matching of the older one is
            # through with (those below `group`; limits from registers only, for timing); a
            # store that would write another blocks it, and in the next cycle the newer
            # frame is dropped whole: every store stops taking it.
            for name, store in stores.items():
                m.d.comb += [store.limit.eq(Mux(running & fresh[name], group, groups)),
                             store.first_ok.eq(~running | (group != 0))]
            m.d.sync += dropped.eq(Cat(*[store.blocked for store in stores.values()]).any())
            with m.If(dropped):
                m.d.sync += [armed.eq(0), for_take.eq(0), *[t.eq(0) for t in taken.values()],
                             *[f.eq(0) for f in fresh.values()]]
            with m.If(start):
                m.d.sync += [*[b.eq(0) for b in behind.values()],
                             *[f.eq(0) for f in fresh.values()]]

        # --- result banks: two groups of D / V / M ----------------------------------------
        pixel = data.StructLayout({"disparity": d_shape, "match": 1, "multi": 1})
        banks = memory.Memory(shape=data.ArrayLayout(pixel, lanes), depth=2 * width, init=[],
                              attrs=NO_COLLISIONS)
        m.submodules.banks = banks
        bank_write = banks.write_port()
        bank_read = banks.read_port(domain="comb")
        bank_data = Signal.like(bank_read.data, reset_less=True)   # the block RAM's register
        full = Signal(2)               # bank b holds a matched group not yet sent

        # --- stage A: addresses --------------------------------------------------------------
        base = Signal(range(groups * width + 1))
        x = Signal(range(width))
        top = Signal(d_shape)          # the largest disparity of this cycle's block
        column_top = Signal(d_shape)   # top of the column's first block: n(x) − 1
        # n(x + 1) − 1 = min(near, far, max_step) (column_top_step of x + 1), with
        # near = spp·x + 2·spp − 1 and far = spp·(W − 2 − x), x compared to constants only (the
        # next column may start in the very next cycle): near <= far up to column `middle`,
        # near <= max_step up to `near_end`, far <= max_step from `far_start` ((W − 3) // 2,
        # Dmax − 1 and W − 2 − Dmax in the paper's rule).
        def near_of(col):
            return spp * col + 2 * spp - 1

        def far_of(col):
            return spp * (width - 2 - col)

        middle = max((col for col in range(width) if near_of(col) <= far_of(col)), default=-1)
        near_end = max((col for col in range(width) if near_of(col) <= top_step), default=-1)
        far_start = min((col for col in range(width) if far_of(col) <= top_step),
                        default=width)
        next_top = Signal(d_shape)
        m.d.comb += next_top.eq(Mux(x <= middle,
                                    Mux(x <= near_end, spp * x + (2 * spp - 1), top_step),
                                    Mux(x >= far_start, spp * (width - 2) - spp * x, top_step)))
        first_top = column_top_step(c, 0)     # the first column of every group

        bank = group[0]
        go = Signal()
        # (`available` is at most `groups`, and `group` is `groups` once a frame's last block
        # has gone: a group below `available` is one of a frame running.)
        m.d.comb += go.eq((group < available) & ~full.bit_select(bank, 1))
        m.d.comb += self.busy.eq(go)

        reads_r = stores["right"].read
        reads_l = stores["left"].read
        read_c = stores["center"].read[0]
        disparities = [Signal(range(-p, top_step + 1), name=f"d_{j}") for j in range(p)]
        m.d.comb += [d.eq(Cat(top, 0).as_signed() - j) for j, d in enumerate(disparities)]
        # The offsets of each step (model.side_offsets): R(x − a), L(x + b).
        if spp == 1:
            offsets = [(d, d) for d in disparities]
        else:
            offsets = [(d >> 1, d - (d >> 1)) for d in disparities]

        # A block of P disparities as it moves through the stages.
        block_layout = data.StructLayout({
            "first": 1,          # first block of the column
            "last": 1,           # last block of the column
            "last_column": 1,
            "x": range(width),
            "bank": 1,
            "d": data.ArrayLayout(disparities[0].shape(), p),
        })

        # Stage A: this cycle's block registered, with the read addresses (so that no adder
        # stands between a register and a block RAM's address).
        a_block = Signal(block_layout)
        a_right = [Signal.like(r.addr, name=f"a_right_{k}") for k, r in enumerate(reads_r)]
        a_left = [Signal.like(r.addr, name=f"a_left_{k}") for k, r in enumerate(reads_l)]
        a_centre = Signal.like(read_c.addr)
        m.d.sync += a_valid.eq(go)
        with m.If(go):
            m.d.sync += [
                a_block.first.eq(top == column_top),
                a_block.last.eq(top < p),
                a_block.last_column.eq(x == width - 1),
                a_block.x.eq(x),
                a_block.bank.eq(bank),
                *[a_block.d[k].eq(d) for k, d in enumerate(disparities)],
                *[ar.eq(base + x - a) for ar, (a, _) in zip(a_right, offsets)],   # R(x − a)
                *[al.eq(base + x + b) for al, (_, b) in zip(a_left, offsets)],    # L(x + b)
                a_centre.eq(base + x),
            ]
        for k in range(p):
            m.d.comb += [reads_r[k].addr.eq(a_right[k]), reads_r[k].en.eq(a_valid),
                         reads_l[k].addr.eq(a_left[k]), reads_l[k].en.eq(a_valid)]
        m.d.comb += [read_c.addr.eq(a_centre), read_c.en.eq(a_valid)]

        # Stage B's view of the block (registered with the reads).
        b_block = Signal(block_layout)
        m.d.sync += b_valid.eq(a_valid)
        with m.If(a_valid):
            m.d.sync += b_block.eq(a_block)
        with m.If(go):
            with m.If(top < p):          # the column's last block
                with m.If(x == width - 1):
                    m.d.sync += [x.eq(0), base.eq(base + width), group.eq(group + 1)]
                    # The first column of every group matches d = 0 only (and ½).
                    m.d.sync += [top.eq(first_top), column_top.eq(first_top)]
                with m.Else():
                    m.d.sync += [x.eq(x + 1), top.eq(next_top), column_top.eq(next_top)]
            with m.Else():
                m.d.sync += top.eq(top - p)
        with m.If(start):
            m.d.sync += [group.eq(0), base.eq(0), x.eq(0), top.eq(first_top),
                         column_top.eq(first_top)]
        at_end = Signal()              # this cycle's block is the frame's last
        m.d.comb += at_end.eq((top < p) & (x == width - 1) & (group == groups - 1))
        m.d.sync += [ended.eq(go & at_end), was_running.eq(start | running)]

        # Stages B2, B3 and C: stage B's view and the reads registered three times more: a
        # block RAM's clock-to-output time leaves no room for the gates in the same cycle, nor
        # for a route across the chip (the P copies of the side stores spread over it), so
        # each read lands in flip-flops that can sit beside its block RAM, then goes halfway,
        # then to those of the gates.
        b2_block = Signal(block_layout)
        b3_block = Signal(block_layout)
        c_block = Signal(block_layout)
        m.d.sync += [b2_valid.eq(b_valid), b3_valid.eq(b2_valid), c_valid.eq(b3_valid)]
        with m.If(b_valid):
            m.d.sync += b2_block.eq(b_block)
        with m.If(b2_valid):
            m.d.sync += b3_block.eq(b2_block)
        with m.If(b3_valid):
            m.d.sync += c_block.eq(b3_block)
        # The reads are taken in every cycle (plain flip-flops: no enable logic between the
        # block RAM and them); stage C looks at them only when c_valid.
        reads = [*reads_r, *reads_l, read_c]
        landed = [Signal.like(r.data, name=f"landed_{k}") for k, r in enumerate(reads)]
        midway = [Signal.like(r.data, name=f"midway_{k}") for k, r in enumerate(reads)]
        taken_reads = [Signal.like(r.data, name=f"read_{k}") for k, r in enumerate(reads)]
        m.d.sync += [*[near.eq(r.data) for near, r in zip(landed, reads)],
                     *[mid.eq(near) for mid, near in zip(midway, landed)],
                     *[far.eq(mid) for far, mid in zip(taken_reads, midway)]]
        right_data, left_data = taken_reads[:p], taken_reads[p:2 * p]
        centre_data = taken_reads[-1]

        # --- stage C: the AND3 gates and the D / V / M registers of the column -------------
        centre = centre_data
        state = [Signal(pixel, name=f"column_{lane}") for lane in range(lanes)]
        result = [Signal(pixel, name=f"result_{lane}") for lane in range(lanes)]
        for lane in range(lanes):
            hits = []
            for k in range(p):
                r = right_data[k][lane].as_value()
                l_ = left_data[k][lane].as_value()
                gate = (r & centre[lane].as_value() & l_).any()  # OR over polarity
                hits.append(gate & (c_block.d[k] >= 0))
            old = Signal(pixel, name=f"old_{lane}")
            m.d.comb += old.eq(Mux(c_block.first, 0, state[lane]))
            # Descending d: the first hit of the block is its largest d (§4.3: keep nearest).
            any_hit, two_hits, first_hit = _first_hit(hits, [c_block.d[k] for k in range(p)])
            m.d.comb += [
                result[lane].match.eq(old.match | any_hit),
                result[lane].disparity.eq(Mux(old.match, old.disparity, first_hit)),
                result[lane].multi.eq(old.multi | two_hits | (old.match & any_hit)),
            ]
            with m.If(c_valid):
                m.d.sync += state[lane].eq(result[lane])

        # --- stage D: a column's D / V / M into its bank, from the column registers (the
        # bank's block RAMs may sit far from the gates) -------------------------------------
        d_write = Signal()
        d_addr = Signal.like(bank_write.addr)
        set_full = Signal(2)
        m.d.sync += [
            d_valid.eq(c_valid),
            d_write.eq(c_valid & c_block.last),
            d_addr.eq(c_block.bank * width + c_block.x),
            set_full.eq(Mux(c_valid & c_block.last & c_block.last_column, 1 << c_block.bank, 0)),
        ]
        m.d.comb += [
            bank_write.addr.eq(d_addr),
            bank_write.en.eq(d_write),
            bank_write.data.eq(Cat(*[s.as_value() for s in state])),
        ]

        # --- output: the banks in raster order ----------------------------------------------
        # Three stages that advance together: the bank read (`read_valid`, with the lane and
        # `first` of the pixel being read), the word register (a block RAM's output feeds no
        # logic) and the output register, which takes the word's lane, so that `o` leaves
        # from flip-flops.
        out_group = Signal(range(groups + 1))
        out_lane = Signal(range(lanes))
        out_x = Signal(range(width))
        out_bank = out_group[0]
        read_valid = Signal()
        read_lane = Signal(range(lanes))
        read_first = Signal()
        word = Signal.like(bank_read.data)
        word_valid = Signal()
        word_lane = Signal(range(lanes))
        word_first = Signal()
        advance = Signal()
        clear_full = Signal(2)
        has_next = Signal()
        m.d.comb += [
            advance.eq(~self.o.valid | self.o.ready),
            has_next.eq(~idle & (out_group < groups) & full.bit_select(out_bank, 1)),
            bank_read.addr.eq(out_bank * width + out_x),
        ]
        # (Read only when a pixel is read out: a bank being filled is never read.)
        read_now = advance & has_next
        shown = Signal(pixel)
        m.d.comb += shown.eq(word.as_value().word_select(word_lane, pixel.size))
        with m.If(read_now):
            m.d.sync += bank_data.eq(read_value(bank_read, bank_write))
        with m.If(advance):
            m.d.sync += [
                read_valid.eq(has_next),
                word.eq(bank_data),
                word_valid.eq(read_valid),
                word_lane.eq(read_lane),
                word_first.eq(read_first),
                self.o.valid.eq(word_valid),
                self.o.payload.disparity.eq(shown.disparity),
                self.o.payload.match.eq(shown.match),
                self.o.payload.multi.eq(shown.multi),
                self.o.payload.first.eq(word_first),
            ]
            with m.If(has_next):
                at_first = (out_group == 0) & (out_lane == 0) & (out_x == 0)
                m.d.sync += [read_lane.eq(out_lane), read_first.eq(at_first)]
                with m.If(at_first):
                    m.d.sync += out_number.eq(matching_number)
                with m.If(out_x == width - 1):
                    m.d.sync += out_x.eq(0)
                    with m.If(out_lane == lanes - 1):
                        m.d.sync += [out_lane.eq(0), out_group.eq(out_group + 1)]
                        m.d.comb += clear_full.eq(1 << out_bank)
                    with m.Else():
                        m.d.sync += out_lane.eq(out_lane + 1)
                with m.Else():
                    m.d.sync += out_x.eq(out_x + 1)
        m.d.sync += full.eq((full | set_full) & ~clear_full)
        # The frame is done when its last pixel has been taken from `o`.
        m.d.comb += finished.eq(~idle & (out_group == groups) & ~read_valid & ~word_valid &
                                advance)
        with m.If(finished):
            m.d.sync += out_group.eq(0)
        return m
