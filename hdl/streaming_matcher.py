"""Streaming stereo matching: every disparity in the same cycle, no frame stores (§4.3).

The paper's :class:`~trinocular.hdl.matcher.Matcher` stores whole frames and matches them row
group by row group, a few disparities a cycle. This unit matches the three segment streams as
they arrive: a window of the left row (the centre pixel's future) and of the right row (its
past) slides with the stream, so every ``hit_s`` is a fixed three-input AND of wires, and ``D``
and ``M`` come out of a pipelined tree over the hit vector. The rule is the model's
(:func:`trinocular.sim.model.match`); only the schedule differs.
"""

from amaranth.hdl import Cat, Const, Module, Mux, Signal, Value
from amaranth.lib import data, fifo, wiring
from amaranth.lib.wiring import Out

from .config import require_config
from .matcher import FRAME_BITS, matcher_members
from .post_filter import max_cycles_to_done, readout_cycles

__all__ = ["StreamingMatcher", "step_offsets", "alignment_depth", "tree_stages", "map_cycles",
           "window_delay", "pipeline_latency"]

#: The cameras, in the order of their ports.
CAMERAS = ("left", "center", "right")

#: Levels of the first-hit / multi tree between two of its registers.
LEVELS_PER_STAGE = 2


def step_offsets(config, step):
    """``(a, b)``: disparity step ``step`` reads ``R(x − a)``, ``C'(x)`` and ``L(x + b)``.

    ``a = ⌊s/k⌋``, ``b = ⌈s/k⌉`` for ``k`` steps per pixel: the paper's ``a = b = d``, and
    with half-pixel disparities ``d`` and ``d + 1`` for an odd step (the model's
    ``side_offsets``)."""
    k = config.steps_per_pixel
    return step // k, -(-step // k)


def alignment_depth(config):
    """Entries of each camera's alignment FIFO: ``max_camera_skew + W + busy + 2``, ``busy``
    the post filter's cycles after a frame (``max_cycles_to_done + readout_cycles``).

    With ``o`` always ready a camera may start up to ``depth − 3`` cycles after the earliest:
    the pixels the others send meanwhile, and in the three cycles a pixel takes from a camera
    to the join, fit. The rest is the budget of back-pressure on ``o``: in the core, the post
    filter holds the next frame's map for ``busy`` cycles after a frame (frames back to back
    pass whole), and ``o`` may be held off ``W`` cycles more beyond what the cameras' own gaps
    give back, less any skew beyond ``max_camera_skew``."""
    busy = max_cycles_to_done(config) + readout_cycles(config)
    return config.max_camera_skew + config.width + busy + 2


def map_cycles(config, extractor_cycles):
    """Cycles from a frame's first camera pixel to its last result on ``o`` (both counted),
    for cameras in step without gaps and ``o`` always ready: the frame's ``W · H`` pixels, the
    feature extractor's ``extractor_cycles`` (its latency and pipeline), and ``2 + delay +
    latency`` through this unit."""
    # The last camera pixel in cycle W·H − 1, its segment E cycles later, its result 2 + delay
    # + latency after that; both ends counted.
    return (config.width * config.height + extractor_cycles + 2 + window_delay(config) +
            pipeline_latency(config))


def window_delay(config):
    """:attr:`StreamingMatcher.delay` of ``config``: ``max(b_max, 1)``, Dmax."""
    return max(step_offsets(config, config.max_step)[1], 1)


def pipeline_latency(config):
    """:attr:`StreamingMatcher.latency` of ``config``: the taken register, the chains, the hit
    register, :func:`tree_stages` and the output register."""
    return 4 + tree_stages(config)


def tree_stages(config):
    """Registers of the first-hit / multi tree over the ``disparities`` hit bits: one every
    :data:`LEVELS_PER_STAGE` of its ``⌈log2(disparities)⌉`` levels, and one after the last."""
    levels = (config.disparities - 1).bit_length()
    return -(-levels // LEVELS_PER_STAGE)


class StreamingMatcher(wiring.Component):
    """Dual matching of three segment streams, one pixel per clock, every disparity at once.

    For every pixel and every disparity step ``s = 0 … max_step`` with offsets ``(a, b)``
    (:func:`step_offsets`) and ``a ≤ x ≤ W−1−b``::

        hit_s(y, x) = OR over polarity of  R(y, x−a) & C'(y, x) & L(y, x+b)

    ``C'`` the centre's segments widened to three pixels (0 outside the row); ``D`` is the
    largest step that hit, ``V`` that one did, ``M`` that more than one did — the model's
    :func:`~trinocular.sim.model.match` bit for bit.

    **Datapath.** Each camera's stream enters an alignment FIFO (:func:`alignment_depth`
    entries of 3 bits); a pixel position is taken from all three FIFOs together once each holds
    it. The taken pixels shift through one register chain per camera; the centre pixel being
    matched is ``delay = max(b_max, 1)`` positions behind the newest, so the chain holds its
    left-camera future ``L(x … x + b_max)``, its right-camera past ``R(x − a_max … x)`` and its
    centre neighbours. The ``disparities`` AND3 gates per polarity read fixed taps of the
    chains; thermometer masks of the centre's column keep ``x − a`` and ``x + b`` in the row,
    so a window that reaches into the next row or frame never hits. The hit vector is
    registered, then reduced by a tree of :func:`tree_stages` registered stages to
    ``(D, V, M)``, then registered on ``o``.

    **Frames.** Pixels are counted in the taken (centre) stream from ``first``; after a
    frame's last pixel the unit shifts empty positions in by itself while no camera has its
    next pixel, so the last ``delay`` pixels' results leave without waiting for another
    frame. No frame is dropped at any camera pace up to one pixel per clock; there is no
    frame store and nothing to overlap.

    **Latency and throughput.** One pixel per clock. A pixel's result is on ``o``
    :attr:`latency` cycles after the pixel ``delay`` positions after it (or the empty position
    that stands for it) was taken, with ``o`` ready; a pixel is taken two cycles after the
    last of the three cameras sent it (the FIFO's latency). With the cameras in step and no
    gaps, a pixel's result is on ``o`` ``2 + delay + latency`` cycles after it was sent.

    **Back-pressure.** ``o`` may be held off: the whole pipeline waits, and the cameras' pixels
    wait in the FIFOs. A camera pixel that finds its FIFO full is lost and ``overflow`` pulses;
    the maps from then on are wrong until the cameras are idle long enough for the FIFOs to
    drain and a frame starts. Within :func:`alignment_depth`, ``o`` may be held off for a row's
    worth of cycles beyond the cameras' gaps.

    **Camera skew.** The FIFOs absorb up to ``max_camera_skew`` cycles between the cameras'
    starts. Pixels taken together whose ``first`` flags differ pulse ``skew`` (the cameras are
    out of step; those pixels are matched as they are).

    Parameters
    ----------
    config : StereoConfig
        Size, ``max_disparity``, ``half_disparities``, ``max_camera_skew``.

    Members
    -------
    left, center, right : In(raster stream of :data:`~trinocular.hdl.raster.EDGE_LAYOUT`)
        Each camera's segment bits, one element per pixel, ``first`` on pixel ``(0, 0)``.
        Always ready.
    o : Out(stream of :func:`~trinocular.hdl.matcher.match_layout`)
        D / V / M of every pixel, in raster order; back-pressure allowed.
    ready : Out(1)
        Always high: every frame the cameras send is matched.
    frame : Out(8)
        Number of the frame whose map is on ``o`` (or was last): its start's, see ``started``.
    busy : Out(1)
        A position moved into the gates this cycle.
    hold : In(1)
        Ignored (the paper matcher's; here back-pressure on ``o`` holds the pipeline).
    idle : Out(1)
        Nothing in flight: the FIFOs and the pipeline are empty, every result is out.
    stray : In(:data:`~trinocular.hdl.matcher.CAMERA_FLAGS`)
        A camera sent pixels outside any frame: the frame being taken is spoilt.
    fault : Out(1)
        The frame whose pixels are on ``o`` is spoilt (a pixel lost to ``overflow``, ``skew``
        or ``stray`` while it was taken, or between it and the frame before); final by its
        last pixel.
    skew : Out(1)
        Pixels taken together disagree on ``first`` (one cycle, registered).
    overflow : Out(1)
        A camera's pixel was lost: its FIFO was full (one cycle, the cycle after).
    new_frame : Out(1)
        A frame starts on the cameras: the first of its three ``first`` pixels (one cycle).
    started : Out(8)
        Frames started since reset (the number of the newest), modulo 256.

    Raises
    ------
    TypeError
        ``config`` is not a :class:`StereoConfig`.
    """

    def __init__(self, config):
        self._config = require_config(config)
        super().__init__({**matcher_members(config), "overflow": Out(1)})

    @property
    def config(self):
        return self._config

    @property
    def matching_cycles_per_frame(self):
        """Cycles of matching per frame: one position a cycle, ``W · H``."""
        return self._config.width * self._config.height

    @property
    def delay(self):
        """Positions between the centre pixel being matched and the newest pixel taken."""
        return window_delay(self._config)

    @property
    def latency(self):
        """Cycles from the cycle in which the position ``delay`` after a pixel is taken from the
        FIFOs to the first cycle of that pixel's result on ``o`` (``o`` ready): the taken
        register, the chains, the hit register, the tree's stages and the output register."""
        return pipeline_latency(self._config)

    def elaborate(self, platform):
        m = Module()
        config = self._config
        delay = self.delay
        steps = [step_offsets(config, s) for s in range(config.disparities)]
        a_max = max(a for a, _ in steps)
        b_max = max(b for _, b in steps)

        # The pipeline moves when its output register is empty or being taken.
        out_valid = Signal()
        en = Signal()
        m.d.comb += en.eq(~out_valid | self.o.ready)

        # --- alignment: one FIFO per camera; a position is taken from all three at once ---
        heads, lost = {}, []
        for camera in CAMERAS:
            port = getattr(self, camera)
            queue = fifo.SyncFIFOBuffered(width=3, depth=alignment_depth(config))
            m.submodules[f"{camera}_fifo"] = queue
            m.d.comb += [queue.w_data.eq(Cat(Value.cast(port.payload.data), port.payload.first)),
                         queue.w_en.eq(port.valid)]
            lost.append(port.valid & ~queue.w_rdy)
            heads[camera] = queue
        m.d.sync += self.overflow.eq(Cat(*lost).any())

        # The taken position waits in a register (the FIFOs' block RAM outputs are slow).
        available = Cat(*(q.r_rdy for q in heads.values())).all()
        for queue in heads.values():
            m.d.comb += queue.r_en.eq(en & available)
        held = Signal()                       # the register holds a taken position
        edges = {camera: Signal(2, name=f"{camera}_taken") for camera in CAMERAS}
        firsts = {camera: Signal(name=f"{camera}_first_taken") for camera in CAMERAS}
        with m.If(en):
            m.d.sync += held.eq(available)
            for camera, queue in heads.items():
                m.d.sync += [edges[camera].eq(Mux(available, queue.r_data[:2], 0)),
                             firsts[camera].eq(available & queue.r_data[2])]

        pixels = config.width * config.height
        position = Signal(range(pixels))      # index in its frame of the next pixel taken
        between = Signal(init=1)              # a frame's last pixel is taken, the next not yet
        to_flush = Signal(range(delay + 1))   # positions still to shift for that last pixel
        take = Signal()
        empty = Signal()                      # shift an empty position in
        m.d.comb += [take.eq(en & held),
                     empty.eq(en & ~held & between & (to_flush != 0))]
        advance = take | empty
        m.d.sync += self.skew.eq(take & ((firsts["left"] != firsts["center"]) |
                                         (firsts["right"] != firsts["center"])))

        index = Mux(firsts["center"], 0, position)
        with m.If(take):
            m.d.sync += position.eq(Mux(index == pixels - 1, 0, index + 1))
            with m.If(index == pixels - 1):
                m.d.sync += [between.eq(1), to_flush.eq(delay)]
            with m.Elif(firsts["center"]):
                m.d.sync += between.eq(0)
        with m.If(advance & (to_flush != 0) & ~(take & (index == pixels - 1))):
            m.d.sync += to_flush.eq(to_flush - 1)

        # --- the register chains: age k holds the position taken k advances ago ---
        def chain(name, value, length):
            ages = [Signal(len(value), name=f"{name}_{k}") for k in range(length)]
            with m.If(advance):
                m.d.sync += ages[0].eq(value)
                m.d.sync += [ages[k].eq(ages[k - 1]) for k in range(1, length)]
            return ages

        left = chain("left", edges["left"], delay + 1)
        right = chain("right", edges["right"], delay + a_max + 1)
        center = chain("center", edges["center"], delay + 2)
        real = chain("real", take, delay + 1)               # a pixel, not an empty position
        first = chain("first", firsts["center"], delay + 1)

        # The matched pixel is at age `delay`. Its column, and thermometer masks of the
        # offsets that stay in its row, follow it: on an advance the pixel at age delay − 1
        # becomes the matched one.
        column = Signal(range(config.width))
        low = Signal(a_max + 1)       # bit a: x − a ≥ 0
        high = Signal(b_max + 1)      # bit b: x + b ≤ W − 1
        high_at_zero = (1 << min(b_max + 1, config.width)) - 1
        with m.If(advance & real[delay - 1]):
            with m.If(first[delay - 1] | (column == config.width - 1)):
                m.d.sync += [column.eq(0), low.eq(1), high.eq(high_at_zero)]
            with m.Else():
                shrink = column + 1 + b_max > config.width - 1
                m.d.sync += [column.eq(column + 1),
                             low.eq(Cat(Const(1, 1), low[:-1]) if a_max else 1),
                             high.eq(Mux(shrink, high >> 1, high))]

        # --- the AND3 gates: every step, both polarities, in one cycle (§4.3) ---
        widened = (center[delay] |
                   Mux(column != 0, center[delay + 1], 0) |
                   Mux(column != config.width - 1, center[delay - 1], 0))
        hits = Signal(config.disparities)
        m.d.comb += hits.eq(Cat(*(
            (right[delay + a] & widened & left[delay - b]).any() & low[a] & high[b]
            for a, b in steps)))

        # The position at age `delay` is fresh when the last advance brought it there.
        fresh = Signal()
        with m.If(en):
            m.d.sync += fresh.eq(advance & real[delay - 1])

        # --- registered hits, then the first-hit / multi tree (§4.3: the nearest wins) ---
        node = data.StructLayout({"any": 1, "multi": 1, "step": range(config.disparities)})
        stage_valid = Signal()
        pipeline_valid = [stage_valid]
        stage_first = Signal()
        level = [Signal(node, name=f"hit_{s}") for s in range(config.disparities)]
        with m.If(en):
            m.d.sync += [stage_valid.eq(fresh), stage_first.eq(first[delay])]
            for s, leaf in enumerate(level):
                m.d.sync += [leaf.any.eq(hits[s]), leaf.multi.eq(0), leaf.step.eq(s)]
        depth = 0
        while len(level) > 1:
            pairs = []
            for k in range(0, len(level), 2):
                if k + 1 == len(level):
                    pairs.append(level[k])
                    continue
                near, far = level[k + 1], level[k]        # the larger step is nearer
                joined = Signal(node, name=f"node_{depth}_{k // 2}")
                m.d.comb += [joined.any.eq(near.any | far.any),
                             joined.multi.eq(near.multi | far.multi | (near.any & far.any)),
                             joined.step.eq(Mux(near.any, near.step, far.step))]
                pairs.append(joined)
            level = pairs
            depth += 1
            if depth % LEVELS_PER_STAGE == 0 or len(level) == 1:
                registered = [Signal(node, name=f"stage_{depth}_{k}") for k in range(len(level))]
                valid = Signal(name=f"stage_{depth}_valid")
                starts = Signal(name=f"stage_{depth}_first")
                with m.If(en):
                    m.d.sync += [r.eq(v) for r, v in zip(registered, level)]
                    m.d.sync += [valid.eq(stage_valid), starts.eq(stage_first)]
                level, stage_valid, stage_first = registered, valid, starts
                pipeline_valid.append(valid)

        # --- the output register ---
        result = level[0]
        with m.If(en):
            m.d.sync += [out_valid.eq(stage_valid),
                         self.o.payload.disparity.eq(result.step),
                         self.o.payload.match.eq(result.any),
                         self.o.payload.multi.eq(result.multi),
                         self.o.payload.first.eq(stage_first)]
        m.d.comb += self.o.valid.eq(out_valid)

        # --- frame numbers: a frame starts with the first camera to send its `first` ---
        m.d.comb += [self.ready.eq(1), self.busy.eq(advance)]
        counts = {camera: Signal(FRAME_BITS, name=f"{camera}_starts") for camera in CAMERAS}
        starting = [getattr(self, camera).valid & getattr(self, camera).payload.first
                    for camera in CAMERAS]
        leads = Cat(*(start & (counts[camera] == self.started)
                      for camera, start in zip(CAMERAS, starting))).any()
        m.d.comb += self.new_frame.eq(leads)
        with m.If(leads):
            m.d.sync += self.started.eq(self.started + 1)
        for camera, start in zip(CAMERAS, starting):
            with m.If(start):
                m.d.sync += counts[camera].eq(counts[camera] + 1)
        # The centre's count at the join numbers the frame taken; a frame's first result
        # reaches `o` long before the next frame's first pixel is taken (a frame is longer
        # than the pipeline), so one register carries the number down.
        joined = Signal(FRAME_BITS)
        with m.If(take & firsts["center"]):
            m.d.sync += joined.eq(joined + 1)
        with m.If(en & stage_valid & stage_first):      # with the first result on `o`
            m.d.sync += self.frame.eq(joined)

        # --- faults: what spoils the frame being taken, final once its last pixel is taken ---
        spoiling = self.overflow | self.skew | (Value.cast(self.stray) != 0)
        spoilt = Signal()            # the frame being taken (or the next, between frames)
        spoilt_last = Signal()       # the frame whose last pixel was taken last
        done_taking = Signal()       # the frame on `o` has all its pixels taken
        with m.If(take & (index == pixels - 1)):
            m.d.sync += [spoilt_last.eq(spoilt | spoiling), spoilt.eq(spoiling),
                         done_taking.eq(1)]
        with m.Else():
            with m.If(spoiling):
                m.d.sync += spoilt.eq(1)
            with m.If(self.o.valid & self.o.ready & self.o.payload.first):
                m.d.sync += done_taking.eq(0)
        m.d.comb += self.fault.eq(Mux(done_taking, spoilt_last, spoilt))

        stages_empty = ~Cat(held, fresh, *pipeline_valid, out_valid).any()
        fifos_empty = Cat(*(q.level == 0 for q in heads.values())).all()
        m.d.comb += self.idle.eq(fifos_empty & stages_empty & between & (to_flush == 0))
        return m
