"""Drive the gateware in the Amaranth simulator: raster streams in, maps out.

The helpers here are what the tests and the ``amaranth`` backend share: :func:`stream_put` and
:func:`collect` (the two sides of a raster stream, as separate async testbenches),
:func:`gap_pattern` (seeded camera blanking), :func:`run_window_unit` (one window unit over a
frame) and :func:`run_feature_extractors` (the three cameras through
:class:`~trinocular.hdl.feature_extractor.FeatureExtractor`, optionally with a VCD).
"""

from pathlib import Path

import numpy as np
from amaranth.hdl import Elaboratable, Module, Shape
from amaranth.lib import data
from amaranth.sim import Simulator

from ..hdl.feature_extractor import FeatureExtractor

__all__ = [
    "CLOCK_PERIOD", "gap_pattern", "stream_put", "collect", "decoder", "simulate", "raster",
    "run_window_unit",
    "run_feature_extractors", "FEATURE_PORTS",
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


async def stream_put(ctx, stream, elements, gaps=None):
    """Send ``elements`` (raw payload integers) into an always-ready ``stream``, one per clock.

    ``gaps[k]`` idle cycles (``valid`` low) go before element ``k`` (none after the end of
    ``gaps``).
    """
    for k, element in enumerate(elements):
        if gaps is not None and k < len(gaps) and gaps[k]:
            ctx.set(stream.valid, 0)
            await ctx.tick().repeat(int(gaps[k]))
        ctx.set(stream.valid, 1)
        ctx.set(stream.payload.as_value(), element)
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
    async for _, _, valid, raw in ctx.tick().sample(stream.valid, stream.payload.as_value()):
        if valid:
            out.append(raw)
            if len(out) == count:
                return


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
    for name, unit in top.units.items():
        per_frame = [{"firsts": {}} for _ in range(frames)]
        for port, stage in FEATURE_PORTS.items():
            decode = decoder(getattr(unit, port).payload.shape())
            values = raw[name][port]
            for f in range(frames):
                image, firsts = _unpack(values[f * pixels:(f + 1) * pixels], decode, config,
                                        edge=port != "gradient")
                per_frame[f][stage] = image
                per_frame[f]["firsts"][stage] = firsts
        maps[name] = per_frame
    return maps, cycles[0]
