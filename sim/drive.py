"""Drive the gateware in the Amaranth simulator: raster streams in, maps out.

The helpers here are what the tests and the ``amaranth`` backend share: :func:`stream_put` and
:func:`collect` (the two sides of a raster stream, as separate async testbenches),
:func:`gap_pattern` (seeded camera blanking), :func:`run_window_unit` (one window unit over a
frame) and :func:`run_feature_extractors` (the three cameras through
:class:`~trinocular.hdl.feature_extractor.FeatureExtractor`, optionally with a VCD).
"""

from pathlib import Path

import numpy as np
from amaranth.hdl import ClockDomain, Elaboratable, Module, Shape, Value, signed
from amaranth.lib import data
from amaranth.sim import Simulator

from ..hdl.core import CAMERAS, ERROR_LAYOUT, StereoCore
from ..hdl.feature_extractor import FeatureExtractor
from ..hdl.matcher import Matcher
from ..hdl.post_filter import PostFilter, histogram_fields
from ..hdl.raster import EDGE_LAYOUT, input_layout
from ..hdl.tables import GRADIENT_BITS
from .result import SUPPORT_MAPS

__all__ = [
    "CLOCK_PERIOD", "gap_pattern", "stream_put", "collect", "decoder", "simulate", "raster",
    "run_window_unit",
    "run_feature_extractors", "FEATURE_PORTS", "collect_ready", "run_core", "field_reader",
    "run_matcher", "run_post_filter", "camera_gaps", "ready_pattern", "feature_frame",
    "run_tracker", "TRACKER_FIELDS", "maps_of",
]

#: Simulated clock period, seconds (a 100 MHz pixel clock; only VCD time stamps depend on it).
CLOCK_PERIOD = 1e-8

#: The feature extractor's output ports, and the model's name for each map.
FEATURE_PORTS = {"gradient": "gradient", "edges": "edges", "o": "segments"}


def gap_pattern(count, probability, seed, max_gap=4):
    """Idle cycles before each of ``count`` elements: seeded, 0 with ``1 − probability``.

    Returns an int array; ``probability`` 0 (or ``None``) gives no gaps at all.
    """
    if not probability:
        return np.zeros(count, dtype=np.int64)
    rng = np.random.default_rng(seed)
    gaps = rng.integers(1, max_gap + 1, size=count)
    return np.where(rng.random(count) < probability, gaps, 0)


def camera_gaps(count, probability, seed, frame, camera):
    """The gap pattern of frame ``frame`` on camera number ``camera`` (0 = left) of a run.

    One seeding scheme for the core's testbenches and the Verilator harness, so that the same
    arguments give both simulators the same stimulus, cycle for cycle.
    """
    return gap_pattern(count, probability, seed + 17 * frame + camera)


def ready_pattern(stalls, seed):
    """``ready`` of a back-pressured stream on each cycle (cyclic): low on a seeded random
    fraction ``stalls`` of the cycles, shared by the testbenches and the Verilator harness."""
    if not stalls:
        return np.ones(1, dtype=np.uint8)
    return (np.random.default_rng(seed + 5).random(1 << 16) >= stalls).astype(np.uint8)


def _finisher(through, sent):
    """A testbench that ends the run once every camera has sent its frames and ``through``
    is high (the last frame taken is through), two cycles later."""
    async def finisher(ctx):
        await ctx.tick()
        while len(sent) < len(CAMERAS) or not ctx.get(through):
            await ctx.tick()
        await ctx.tick().repeat(2)
    return finisher


async def stream_put(ctx, stream, elements, gaps=None):
    """Send ``elements`` (raw payload integers) into an always-ready ``stream``, one per clock.

    ``gaps[k]`` idle cycles (``valid`` low) go before element ``k`` (none after the end of
    ``gaps``).
    """
    for k, element in enumerate(elements):
        if gaps is not None and k < len(gaps) and gaps[k]:
            ctx.set(stream.valid, 0)
            for _ in range(int(gaps[k])):
                await ctx.tick()     # (`repeat` would raise at a reset of the domain)
        ctx.set(stream.valid, 1)
        ctx.set(Value.cast(stream.payload), element)
        await ctx.tick()
    ctx.set(stream.valid, 0)


def decoder(layout):
    """A function from a raw payload integer to ``(data, first, inside)`` for ``layout``.

    ``data`` is an int (signed where the field is) or, for a two-field edge struct, the pair
    ``(pos, neg)``; ``inside`` is ``None`` when the layout has no such field.
    """
    field = layout["data"]
    shape = field.shape
    width = Shape.cast(shape).width
    signed = not isinstance(shape, data.Layout) and Shape.cast(shape).signed
    first_bit = layout["first"].offset
    inside_bit = layout["inside"].offset if "inside" in layout.members else None
    mask = (1 << width) - 1

    def decode(raw):
        value = (raw >> field.offset) & mask
        if signed and value >> (width - 1):
            value -= 1 << width
        inside = None if inside_bit is None else (raw >> inside_bit) & 1
        return value, (raw >> first_bit) & 1, inside
    return decode


async def collect(ctx, stream, count, out):
    """Receive ``count`` raw payloads from an always-ready ``stream`` into the list ``out``.

    Only elements with ``valid`` are taken.
    """
    async for _, _, valid, raw in ctx.tick().sample(stream.valid, Value.cast(stream.payload)):
        if valid:
            out.append(raw)
            if len(out) == count:
                return


async def collect_ready(ctx, stream, count, out, stalls=None):
    """Receive ``count`` raw payloads from a ``stream`` with back-pressure into ``out``.

    ``stalls[k]`` cycles of ``ready`` low come before the ``k``-th element is taken (none after
    the end of ``stalls``).
    """
    k = 0
    while len(out) < count:
        if stalls is not None and k < len(stalls) and stalls[k]:
            ctx.set(stream.ready, 0)
            await ctx.tick().repeat(int(stalls[k]))
        ctx.set(stream.ready, 1)
        raw, = await ctx.tick().sample(Value.cast(stream.payload)).until(stream.valid)
        out.append(raw)
        k += 1
    ctx.set(stream.ready, 0)


def simulate(dut, *testbenches, background=(), vcd=None, traces=()):
    """Run ``testbenches`` (async functions of ``ctx``) on ``dut`` until they all return.

    ``background`` testbenches run alongside without keeping the simulation going; ``vcd``
    writes a waveform of ``traces`` (and every signal of ``dut``) with a GTKWave save file
    beside it (same name, ``.gtkw``).
    """
    sim = Simulator(dut)
    sim.add_clock(CLOCK_PERIOD)
    for tb in testbenches:
        sim.add_testbench(tb)
    for tb in background:
        sim.add_testbench(tb, background=True)
    if vcd is None:
        sim.run()
        return
    vcd = Path(vcd)
    with sim.write_vcd(str(vcd), str(vcd.with_suffix(".gtkw")), traces=traces):
        sim.run()


def raster(image, layout):
    """The raw payloads of one frame of ``image`` for a raster stream of ``layout``.

    ``image`` holds the ``data`` values (for an edge struct, ``pos | neg << 1``); pixel
    ``(0, 0)`` gets ``first``.
    """
    field = layout["data"]
    mask = (1 << Shape.cast(field.shape).width) - 1
    flat = (np.asarray(image).ravel().astype(np.int64) & mask) << field.offset
    flat[0] |= 1 << layout["first"].offset
    return flat.tolist()


def run_window_unit(dut, frames, gaps=None):
    """Run a window unit (gradient, thinning, segment filter) over ``frames``, back to back.

    Sends every frame's elements (``gaps`` idle cycles before each, see :func:`gap_pattern`),
    then ``dut.latency`` run-out elements; returns ``(outputs, firsts)``: the output data of the
    elements with ``inside``, in order, and their ``first`` flags.
    """
    layout = dut.i.payload.shape()
    elements = [e for frame in frames for e in raster(frame, layout)]
    elements += [0] * dut.latency
    raw = []
    count = len(elements)

    async def producer(ctx):
        await stream_put(ctx, dut.i, elements, gaps)

    async def consumer(ctx):
        await collect(ctx, dut.o, count, raw)

    simulate(dut, producer, consumer)
    decode = decoder(dut.o.payload.shape())
    decoded = [decode(r) for r in raw]
    inside = [(value, first) for value, first, ins in decoded if ins]
    return [v for v, _ in inside], [f for _, f in inside]


class _Cameras(Elaboratable):
    """The three cameras' feature extractors side by side, for one simulation (and one VCD)."""

    def __init__(self, config, table=None):
        self.units = {name: FeatureExtractor(config, table=table)
                      for name in ("left", "center", "right")}

    def elaborate(self, platform):
        m = Module()
        for name, unit in self.units.items():
            m.submodules[name] = unit
        return m


def _unpack(values, decode, config, edge):
    """Raw payloads of one port to a map (or a pair of pos/neg maps), plus the ``first`` flags."""
    decoded = [decode(r) for r in values]
    flat = np.array([v for v, _, _ in decoded], dtype=np.int64)
    firsts = [f for _, f, _ in decoded]
    shape = (config.height, config.width)
    if edge:
        return ((flat & 1).astype(bool).reshape(shape),
                (flat >> 1 & 1).astype(bool).reshape(shape)), firsts
    return flat.astype(np.int8).reshape(shape), firsts


def feature_frame(values_by_port, config):
    """One camera's frame of feature-extractor outputs, from the raw payloads of each port.

    ``values_by_port`` maps a port of :data:`FEATURE_PORTS` to the raw payloads of that frame's
    pixels. Returns ``(maps, firsts)``: ``maps[stage]`` is the gradient (int8) or a
    ``(pos, neg)`` pair of bool maps, ``firsts[stage]`` the ``first`` flag of every pixel.
    """
    maps, firsts = {}, {}
    for port, values in values_by_port.items():
        stage = FEATURE_PORTS[port]
        shape = signed(GRADIENT_BITS) if port == "gradient" else EDGE_LAYOUT
        maps[stage], firsts[stage] = _unpack(values, decoder(input_layout(shape)), config,
                                             edge=port != "gradient")
    return maps, firsts


def run_feature_extractors(config, cameras, *, frames=1, gaps=0.0, seed=0, table=None,
                           vcd=None, progress=None):
    """Run images through the three cameras' feature extractors in the Amaranth simulator.

    Parameters
    ----------
    config : StereoConfig
    cameras : dict
        ``{"left": image or list of images, ...}``; with ``frames`` > 1, lists of that many
        frames, sent back to back.
    gaps : float
        Probability of idle cycles before each pixel (camera blanking), per camera, seeded by
        ``seed``.
    vcd : path, optional
        Write a waveform of the three extractors' ports there, and a GTKWave save file beside it
        (same name, ``.gtkw``).
    progress : callable, optional
        Called once per simulated cycle (for a progress bar).

    Returns
    -------
    (maps, cycles)
        ``maps[camera]`` is a list, one dict per frame, with ``gradient`` (int8) and
        ``edges``/``segments`` as ``(pos, neg)`` bool pairs, and ``firsts`` (the ``first`` flag of
        every output, by port); ``cycles`` is the number of clock cycles simulated.
    """
    top = _Cameras(config, table)
    pixels = config.width * config.height
    raw = {name: {port: [] for port in FEATURE_PORTS} for name in top.units}
    cycles = [0]

    def tick():
        cycles[0] += 1
        if progress is not None:
            progress()

    def frames_of(name):
        images = cameras[name]
        return [images] if frames == 1 and not isinstance(images, (list, tuple)) else images

    testbenches = []
    for k, (name, unit) in enumerate(top.units.items()):
        layout = unit.i.payload.shape()
        elements = [e for image in frames_of(name) for e in raster(image, layout)]
        gap = gap_pattern(len(elements), gaps, seed + k)

        async def producer(ctx, unit=unit, elements=elements, gap=gap):
            await stream_put(ctx, unit.i, elements, gap)
        testbenches.append(producer)
        for port in FEATURE_PORTS:
            async def consumer(ctx, unit=unit, port=port, out=raw[name][port]):
                await collect(ctx, getattr(unit, port), frames * pixels, out)
            testbenches.append(consumer)

    async def clock(ctx):
        async for _ in ctx.tick():
            tick()

    traces = {name: {port: getattr(unit, port) for port in ("i", *FEATURE_PORTS)}
              for name, unit in top.units.items()}
    simulate(top, *testbenches, background=[clock], vcd=vcd, traces=traces)

    maps = {}
    for name in top.units:
        maps[name] = []
        for f in range(frames):
            frame, firsts = feature_frame(
                {port: values[f * pixels:(f + 1) * pixels]
                 for port, values in raw[name].items()}, config)
            maps[name].append({**frame, "firsts": firsts})
    return maps, cycles[0]


def field_reader(layout, name):
    """A function from a raw payload integer (or an int64 array of them) to the value of field
    ``name`` of ``layout``, sign-extended where the field is signed."""
    field = layout[name]
    shape = Shape.cast(field.shape)
    offset, mask = field.offset, (1 << shape.width) - 1

    def read(raw):
        value = (raw >> offset) & mask
        if shape.signed:
            value = value - (((value >> (shape.width - 1)) & 1) << shape.width)
        return value
    return read


def maps_of(raw, config, layout):
    """Raw D / V / M payloads of one frame to the model's ``(disparity, multi)`` maps."""
    values = np.array(raw, dtype=np.int64)
    disparity = field_reader(layout, "disparity")(values)
    match = field_reader(layout, "match")(values).astype(bool)
    multi = field_reader(layout, "multi")(values).astype(bool)
    shape = (config.height, config.width)
    return (np.where(match, disparity, -1).astype(np.int16).reshape(shape),
            multi.reshape(shape))


#: ``(name, bit)`` of every flag of :data:`~trinocular.hdl.core.ERROR_LAYOUT`.
_ERROR_BITS = [(f"{kind}.{camera}" if camera else kind, ERROR_LAYOUT[kind].offset + k)
               for kind in ("short", "stray", "skew")
               for k, camera in enumerate(CAMERAS if kind != "skew" else [None])]


def _reported(map_starts, done_at, resets):
    """``(frame, done)`` index pairs: the frames on ``o`` (first pixels at ``map_starts``)
    that reached their ``done`` (the first not yet paired after their start) with no reset
    in between, and that ``done``."""
    kept, j = [], 0
    for k, begin in enumerate(map_starts):
        while j < len(done_at) and done_at[j] < begin:
            j += 1
        end = done_at[j] if j < len(done_at) else float("inf")
        if not any(begin <= r < end for r in resets):
            kept.append((k, j))
            j += 1
    return kept


async def _start_together(ctx, done, n, ready):
    """A camera testbench's wait before frame ``n``: until all three have sent frame ``n − 1``
    (``done`` counts each camera's frames) and ``ready`` is high, so that the three cameras
    begin it together, as synchronised cameras do, and each one's ``n``-th frame belongs to the
    same start. (A camera that looked at ``ready`` alone, a cycle after another had begun, could
    send its frame ``n`` while the others sent ``n + 1``.)"""
    while min(done) < n:
        await ctx.tick()
    if not ctx.get(ready):
        await ctx.tick().until(ready)


def run_core(config, triplets, *, gaps=0.0, stalls=0.0, seed=0, wait_ready=True, features=False,
             vcd=None, progress=None, max_cycles=None, streams=None, slot_cycles=0,
             offsets=None, resets=(), events=None):
    """Run triplets through the whole :class:`~trinocular.hdl.core.StereoCore`.

    Parameters
    ----------
    triplets : list of (left, center, right)
        The frames each camera sends, in order.
    gaps, stalls : float
        Probability of idle cycles before each pixel (per camera), and the fraction of cycles
        with ``ready`` low on the map stream (back-pressure), seeded by ``seed``.
    wait_ready : bool
        Each camera starts a frame only when the core is ready (a frame trigger); otherwise the
        cameras send their frames back to back and the core drops those it cannot take.
    features : bool
        Also collect every camera's gradient, edge and segment maps from inside the core.
    vcd, progress :
        As for :func:`run_feature_extractors`; ``max_cycles`` stops a simulation that hangs.
    streams : dict of camera name to list of lists of raw payloads, optional
        Replaces ``triplets`` as what the cameras send (faults: frames cut short, frames with
        stray pixels after them, missing frames as empty lists): camera ``c`` begins list
        ``n`` in cycle ``n · slot_cycles + offsets[c]`` (or as soon as it is through the one
        before), whatever the core is doing.
    resets : sequence of int
        Cycles in which the core's reset is asserted (for one cycle each). A frame whose
        ``done`` a reset prevents is not returned; one whose histogram read-out a reset cut
        has ``histogram`` None.
    events : list, optional
        Receives ``(cycle, name)`` for every error pulse of :attr:`StereoCore.errors`:
        ``"short.<camera>"``, ``"stray.<camera>"``, ``"skew"``.

    Returns
    -------
    list of dict
        One per frame the core reported, in order: ``frame`` (its number, from 1),
        ``disparity`` (int16, −1 where no match) and ``multi`` maps, ``histogram`` (int64),
        ``result`` (a dict of the result fields), ``fault``, ``latest`` (a dict of
        :attr:`StereoCore.latest` after ``done``), ``cycles`` (from the frame's first pixel on
        any camera to ``done``), ``map_cycles`` (from the same to its last pixel on ``o``,
        inclusive; both ``None`` with ``streams`` or ``resets``) and, with ``features``,
        ``features[camera]`` as in :func:`run_feature_extractors`.
    """
    for triplet in triplets:
        for camera, image in zip(CAMERAS, triplet):
            if np.shape(image) != (config.height, config.width):
                raise ValueError(f"{camera} image is {np.shape(image)[::-1]}, the "
                                 f"configuration {config.width}x{config.height}")
    core = StereoCore(config)
    timed = streams is None and not resets
    top, reset = core, None
    if resets:
        # The core under a module whose clock domain's reset the testbench can drive.
        top = Module()
        top.domains.sync = domain = ClockDomain("sync")
        top.submodules.core = core
        reset = domain.rst
    offsets = offsets or {}
    pixels = config.width * config.height
    layout = core.o.payload.shape()
    first_of = field_reader(layout, "first")
    clock = [0]
    started = []            # cycle of each frame's first pixel (on the first camera to send)
    sent = []
    pixel_log, histograms, results, map_ends = [], [], [], []
    bin_fields = histogram_fields(config)
    feature_log = {camera: {port: [] for port in FEATURE_PORTS} for camera in CAMERAS}
    done = [0] * len(CAMERAS)      # frames each camera has sent

    def producer(k, camera):
        port = getattr(core, camera)
        layout_in = port.payload.shape()

        async def run(ctx):
            if streams is not None:
                now = 0              # this testbench's own count of cycles
                for n, elements in enumerate(streams[camera]):
                    begin = n * slot_cycles + offsets.get(camera, 0)
                    for _ in range(begin - now):
                        await ctx.tick()     # (`repeat` would raise at a reset)
                    now = max(now, begin)
                    pattern = camera_gaps(len(elements), gaps, seed, n, k)
                    await stream_put(ctx, port, elements, pattern)
                    now += len(elements) + int(pattern[:len(elements)].sum())
            for n, triplet in enumerate(triplets if streams is None else ()):
                if wait_ready:
                    await _start_together(ctx, done, n, core.ready)
                elements = raster(triplet[k], layout_in)
                await stream_put(ctx, port, elements,
                                 camera_gaps(len(elements), gaps, seed, n, k))
                done[k] += 1
            sent.append(camera)
        return run

    map_starts = []         # cycle of each frame's first pixel on `o`

    async def map_consumer(ctx):
        pattern = ready_pattern(stalls, seed).tolist()
        k = 0
        ctx.set(core.o.ready, pattern[0])
        async for _, _, valid, ready, raw, number in ctx.tick().sample(
                core.o.valid, core.o.ready, core.o.payload.as_value(), core.frame):
            if valid and ready:
                if first_of(raw):
                    pixel_log.append((number, []))
                    map_starts.append(clock[0])
                pixel_log[-1][1].append(raw)
            k += 1
            ctx.set(core.o.ready, pattern[k % len(pattern)])

    latest_fields = ("valid", "nearest_disparity", "distance_cm", "frame", "age")

    async def result_consumer(ctx):
        after_done = False
        async for _, _, done, result, fault, latest in ctx.tick().sample(
                core.done, core.result, core.fault, core.latest):
            if after_done:           # `latest` is updated with `done`
                results[-1]["latest"] = {name: int(getattr(latest, name))
                                         for name in latest_fields}
            after_done = done
            if done:
                histograms.append([])    # filled by the read-out after `done`
                results.append({
                    "nearest_disparity": int(result.nearest_disparity),
                    "found": bool(result.found),
                    "peak_count": int(result.peak_count),
                    "distance_cm": int(result.distance_cm),
                    "fault": bool(fault),
                })

    async def histogram_consumer(ctx):
        async for _, _, valid, payload in ctx.tick().sample(core.histogram.valid,
                                                            core.histogram.payload):
            if valid and histograms:
                histograms[-1].append([int(getattr(payload, name)) for name in bin_fields])

    def feature_consumer(camera, port):
        stream_ = getattr(core.extractors[camera], port)

        async def run(ctx):
            async for _, _, valid, raw in ctx.tick().sample(stream_.valid,
                                                           stream_.payload.as_value()):
                if valid:
                    feature_log[camera][port].append(raw)
        return run

    seen = {camera: 0 for camera in CAMERAS}    # frames started on each camera
    done_at = []

    async def counter(ctx):
        # One testbench keeps the time of every event, so that cycle counts are exact.
        ports = [getattr(core, camera) for camera in CAMERAS]
        firsts = [port.valid & port.payload.first for port in ports]
        async for _, _, done, transfer, errors, *starting in ctx.tick().sample(
                core.done, core.o.valid & core.o.ready, core.errors.as_value(), *firsts):
            if events is not None and errors:
                events.extend((clock[0], name) for name, bit in _ERROR_BITS if errors >> bit & 1)
            if reset is not None:
                ctx.set(reset, clock[0] + 1 in resets)
            for camera, start in zip(CAMERAS, starting):
                if start:
                    seen[camera] += 1
                    if len(started) < seen[camera]:
                        started.append(clock[0])
            if done:
                done_at.append(clock[0])
            if transfer:
                map_ends.append(clock[0])
            clock[0] += 1
            if progress is not None:
                progress()
            if max_cycles is not None and clock[0] > max_cycles:
                raise RuntimeError(f"the stereo core did not finish within {max_cycles} cycles")

    background = [map_consumer, result_consumer, histogram_consumer, counter]
    if features:
        background += [feature_consumer(camera, port) for camera in CAMERAS
                       for port in FEATURE_PORTS]
    # The save file shows the core's ports and the extractors' inspection ports; every other
    # signal is in the VCD under its unit (signals a unit shares with its parent appear in the
    # parent's scope too, under a `$n` name, which the save file would pick).
    traces = {"core": {name: getattr(core, name) for name in
                       (*CAMERAS, "o", "histogram", "result", "done", "ready", "frame")},
              **{f"{camera}_features": {port: getattr(core.extractors[camera], port)
                                        for port in ("gradient", "edges")}
                 for camera in CAMERAS}}
    simulate(top, *[producer(k, camera) for k, camera in enumerate(CAMERAS)],
             _finisher(core.matcher.idle & ~core.post_filter.busy, sent), background=background,
             vcd=vcd, traces=traces)

    frames = []
    for index_k, k in _reported(map_starts, done_at, resets):
        number, raw = pixel_log[index_k]
        if len(raw) != pixels or k >= len(results):
            raise RuntimeError(f"frame {number} incomplete: {len(raw)} of {pixels} pixels")
        disparity, multi = maps_of(raw, config, layout)
        bins = (np.array(histograms[k], dtype=np.int64).T
                if len(histograms[k]) == config.disparities else None)
        index = (number - 1) % 256
        timing = timed and index < len(started)
        frames.append({
            "frame": number,
            "disparity": disparity,
            "multi": multi,
            "histogram": bins[0] if bins is not None else None,
            **({name: bins[n] if bins is not None else None
                for n, name in enumerate(SUPPORT_MAPS, 1)} if config.geometry_check else {}),
            "result": {name: value for name, value in results[k].items()
                       if name not in ("fault", "latest")},
            "fault": results[k]["fault"],
            "latest": results[k]["latest"],
            "cycles": done_at[k] - started[index] if timing else None,
            "map_cycles": (map_ends[(k + 1) * pixels - 1] - started[index] + 1
                           if timing else None),
        })
    if features:
        for frame in frames:
            index = (frame["frame"] - 1) % 256
            frame["features"] = {
                camera: feature_frame({port: values[index * pixels:(index + 1) * pixels]
                                       for port, values in feature_log[camera].items()},
                                      config)[0]
                for camera in CAMERAS}
    return frames


def _packed(pair):
    """A (positive, negative) pair of edge maps as the raster stream's 2-bit values."""
    pos, neg = pair
    return np.asarray(pos).astype(np.int64) | np.asarray(neg).astype(np.int64) << 1


def run_matcher(config, frames, *, gaps=0.0, stalls=0.0, seed=0, delays=None):
    """Run segment maps through the :class:`~trinocular.hdl.matcher.Matcher` alone.

    ``frames`` is a list of ``{"left" | "center" | "right": (pos, neg)}``. Each camera waits for
    ``ready`` before each frame unless ``delays`` is given: then camera ``c`` sends its frames
    back to back after ``delays[c]`` idle cycles, and the matcher takes what it can. Returns
    ``(taken, busy, span)``: ``taken`` is a list of ``(frame number, disparity, multi)`` per frame
    the matcher took, ``busy`` the cycles with ``busy`` high, ``span`` the cycles from the first
    busy cycle to the last transfer on ``o``.
    """
    dut = Matcher(config)
    pixels = config.width * config.height
    layout_in = dut.left.payload.shape()
    layout = dut.o.payload.shape()
    first_of = field_reader(layout, "first")
    log = []
    events = {"busy": [], "out": []}
    clock = [0]
    sent = []
    done = [0] * len(CAMERAS)      # frames each camera has sent

    def producer(k, camera):
        port = getattr(dut, camera)

        async def run(ctx):
            if delays is not None and delays[camera]:
                await ctx.tick().repeat(delays[camera])
            for n, frame in enumerate(frames):
                if delays is None:
                    await _start_together(ctx, done, n, dut.ready)
                elements = raster(_packed(frame[camera]), layout_in)
                await stream_put(ctx, port, elements,
                                 camera_gaps(len(elements), gaps, seed, n, k))
                done[k] += 1
            sent.append(camera)
        return run

    async def consumer(ctx):
        pattern = ready_pattern(stalls, seed).tolist()
        ctx.set(dut.o.ready, pattern[0])
        async for _, _, valid, ready, busy, raw, number in ctx.tick().sample(
                dut.o.valid, dut.o.ready, dut.busy, dut.o.payload.as_value(), dut.frame):
            if busy:
                events["busy"].append(clock[0])
            if valid and ready:
                events["out"].append(clock[0])
                if first_of(raw):
                    log.append((number, []))
                log[-1][1].append(raw)
            clock[0] += 1
            ctx.set(dut.o.ready, pattern[clock[0] % len(pattern)])

    simulate(dut, *[producer(k, c) for k, c in enumerate(CAMERAS)], _finisher(dut.idle, sent),
             background=[consumer])
    taken = []
    for number, raw in log:
        if len(raw) != pixels:
            raise RuntimeError(f"frame {number} incomplete: {len(raw)} of {pixels} pixels")
        taken.append((number, *maps_of(raw, config, layout)))
    span = events["out"][-1] - events["busy"][0] + 1 if events["busy"] else 0
    return taken, len(events["busy"]), span


def run_post_filter(config, disparities):
    """Run D maps (−1 where no match) through the :class:`~trinocular.hdl.post_filter.PostFilter`.

    Returns one ``(result dict, histogram, cycles from the last pixel to done, support)`` per
    map; ``support`` holds :data:`SUPPORT_MAPS` with the geometry check, else nothing.
    """
    bin_fields = histogram_fields(config)
    dut = PostFilter(config)
    layout = dut.i.payload.shape()
    out = []
    clock = [0]
    last_pixel = []

    async def producer(ctx):
        await ctx.tick().until(~dut.clearing)
        for d_map in disparities:
            flat = np.asarray(d_map).ravel().astype(np.int64)
            raw = ((np.maximum(flat, 0) << layout["disparity"].offset) |
                   ((flat >= 0).astype(np.int64) << layout["match"].offset))
            raw[0] |= 1 << layout["first"].offset
            await stream_put(ctx, dut.i, raw.tolist())
            last_pixel.append(clock[0] - 1)
            await ctx.tick().until(~dut.busy)

    async def consumer(ctx):
        histogram = []
        async for _, _, done, result, valid, payload in ctx.tick().sample(
                dut.done, dut.result, dut.histogram.valid, dut.histogram.payload):
            clock[0] += 1
            if done:
                out.append([{"nearest_disparity": int(result.nearest_disparity),
                             "found": bool(result.found), "peak_count": int(result.peak_count),
                             "distance_cm": int(result.distance_cm)}, None,
                            clock[0] - 1 - last_pixel[len(out)], {}])
            if valid:
                histogram = [] if payload.first else histogram
                histogram.append([int(getattr(payload, name)) for name in bin_fields])
                if len(histogram) == config.disparities:
                    bins = np.array(histogram, dtype=np.int64).T
                    out[-1][1] = bins[0]
                    out[-1][3] = dict(zip(SUPPORT_MAPS, bins[1:]))

    async def finisher(ctx):
        while len(out) < len(disparities) or out[-1][1] is None:
            await ctx.tick()

    simulate(dut, producer, finisher, background=[consumer])
    return [tuple(item) for item in out]


#: The fields of :func:`~trinocular.hdl.tracker.tracker_output_layout`, as run_tracker reads them.
TRACKER_FIELDS = ("track", "speed_valid", "gap_cm", "closing_speed_cms", "age")


def run_tracker(config, params, inputs, *, gaps=0.0, seed=0):
    """Run per-frame results through the :class:`~trinocular.hdl.tracker.GapTracker`.

    ``inputs`` is a list of dicts of :func:`~trinocular.hdl.tracker.tracker_input_layout`'s
    fields; ``gaps`` is the probability of idle cycles between them. Returns, per input, the
    unit's output (a dict of :data:`TRACKER_FIELDS`) and the cycles from the input's handshake
    to its output.
    """
    from ..hdl.tracker import GapTracker

    dut = GapTracker(config, params)
    rng = np.random.default_rng(seed)
    out, taken = [], []
    clock = [0]

    async def producer(ctx):
        for item in inputs:
            ctx.set(dut.i.valid, 0)
            while rng.random() < gaps:
                await ctx.tick()
            ctx.set(dut.i.valid, 1)
            for name, value in item.items():
                ctx.set(getattr(dut.i.payload, name), value)
            await ctx.tick().until(dut.i.ready)
        ctx.set(dut.i.valid, 0)

    async def consumer(ctx):
        async for _, _, valid, ready, i_valid, payload in ctx.tick().sample(
                dut.o.valid, dut.i.ready, dut.i.valid, dut.o.payload):
            if i_valid and ready:
                taken.append(clock[0])
            if valid:
                out.append(({name: int(getattr(payload, name)) for name in TRACKER_FIELDS},
                            clock[0] - taken[len(out)]))
            clock[0] += 1

    async def finisher(ctx):
        while len(out) < len(inputs):
            await ctx.tick()

    simulate(dut, producer, finisher, background=[consumer])
    return out
