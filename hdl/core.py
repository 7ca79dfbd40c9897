"""The stereo core: three feature extractors, the matcher and the post filter (figure 1)."""

from amaranth.hdl import Module, Signal
from amaranth.lib import stream, wiring
from amaranth.lib.wiring import In, Out

from .config import require_config
from .feature_extractor import FeatureExtractor
from .matcher import FRAME_BITS, Matcher, match_layout
from .matcher import cycles_per_frame as matcher_cycles_per_frame
from .post_filter import PostFilter, histogram_layout, result_layout
from .raster import input_layout, raster_signature

__all__ = ["StereoCore", "CAMERAS", "map_cycles_per_frame"]

#: The three cameras, left to right as seen from behind the car.
CAMERAS = ("left", "center", "right")


def map_cycles_per_frame(config):
    """:attr:`StereoCore.map_cycles_per_frame` of ``config``."""
    latency = 3 * config.width + 6     # FeatureExtractor.latency
    pipeline = 5                       # FeatureExtractor.pipeline_cycles
    return (config.lanes * config.width + latency + pipeline + 3 +
            matcher_cycles_per_frame(config))


class StereoCore(wiring.Component):
    """Trinocular edge-based stereo: from three camera streams to the distance of the vehicle
    in front (Masaki & Gupta 1994, figure 1).

    Each camera's stream goes through its own
    :class:`~trinocular.hdl.feature_extractor.FeatureExtractor` (one pixel per clock, gaps
    allowed, ``first`` on pixel ``(0, 0)``); the :class:`~trinocular.hdl.matcher.Matcher` stores
    the three segment maps of a frame and matches them row group by row group; its D / V / M map
    leaves on ``o`` in raster order and is counted on the way by the
    :class:`~trinocular.hdl.post_filter.PostFilter`, which then finds the nearest peak.

    **Frames.** The matcher is slower than the cameras unless ``parallel_disparities`` is large
    (:attr:`matching_cycles_per_frame` against ``width · height``), so the core takes a frame
    only when ``ready`` is high: from the moment it is idle, the three cameras' next frame
    (the same frame number for all three, see :attr:`frame`) is taken whole; frames that start
    while it is busy go through the feature extractors and are dropped, never mixed with another.
    With ``overlap_frames`` the next frame is taken while the last one is still being matched,
    and its map waits on ``o`` while the post filter finishes the last one; frames the matcher
    cannot keep up with are dropped whole (:class:`~trinocular.hdl.matcher.Matcher`).

    Parameters
    ----------
    config : StereoConfig

    Members
    -------
    left, center, right : In(raster stream of 8-bit pixels)
        The cameras. Always ready.
    o : Out(stream of :func:`~trinocular.hdl.matcher.match_layout`)
        D / V / M of every pixel of each frame taken, raster order; back-pressure allowed (the
        core waits, nothing is lost).
    histogram : Out(always-ready stream of :func:`~trinocular.hdl.post_filter.histogram_layout`)
        ``H[0 … Dmax]`` of each frame taken, after ``done``.
    result : Out(:func:`~trinocular.hdl.post_filter.result_layout`)
        Nearest disparity, found flag, peak count and distance (cm) of the last frame taken.
    done : Out(1)
        ``result`` has just been updated.
    ready : Out(1)
        The core will take the next frame that starts.
    frame : Out(8)
        Number of the frame taken (or about to be), counting the cameras' frames from 1; with
        ``overlap_frames``, of the frame whose map is on ``o`` (or was last), which is also
        the frame of ``result`` at ``done``.

    From a frame's first pixel to its last pixel on ``o`` the core takes
    :attr:`map_cycles_per_frame` cycles (for cameras without gaps and ``o`` always ready), and
    ``done`` follows within :attr:`PostFilter.max_cycles_to_done` cycles of that last pixel.
    """

    def __init__(self, config):
        self._config = require_config(config)
        self.extractors = {camera: FeatureExtractor(config) for camera in CAMERAS}
        self.matcher = Matcher(config)
        self.post_filter = PostFilter(config)
        camera = In(raster_signature(input_layout(8)))
        super().__init__({
            "left": camera,
            "center": camera,
            "right": camera,
            "o": Out(stream.Signature(match_layout(config))),
            "histogram": Out(stream.Signature(histogram_layout(config), always_ready=True)),
            "result": Out(result_layout(config)),
            "done": Out(1),
            "ready": Out(1),
            "frame": Out(FRAME_BITS),
        })

    @property
    def config(self):
        return self._config

    @property
    def matching_cycles_per_frame(self):
        """Cycles of matching per frame: ``(H / lanes) · Σ_x ceil(n(x) / P)``."""
        return self.matcher.matching_cycles_per_frame

    @property
    def map_cycles_per_frame(self):
        """Cycles from a frame's first pixel to its last pixel on ``o`` (both counted).

        For cameras without gaps and ``o`` always ready: the first row group through the
        extractors (``lanes · W`` pixels, :attr:`FeatureExtractor.latency` and its
        ``pipeline_cycles``, one more for the centre's widening, one for the
        frame stores' write register and one for the matcher's registered count of delivered
        groups), then
        :attr:`Matcher.cycles_per_frame`. After the first group the cameras deliver one every
        ``R = lanes · W`` cycles, and the matcher's pace per group is ``max(S, R)`` (matching,
        or sending a group out at one pixel a cycle), never faster than the cameras, so the
        arrival of the later groups never adds to the count.
        ``done`` follows within :attr:`PostFilter.max_cycles_to_done`.
        """
        return map_cycles_per_frame(self._config)

    def elaborate(self, platform):
        m = Module()
        matcher, post = self.matcher, self.post_filter
        # This component's ports first, so that waveforms show them under their own names.
        o_ready = Signal()
        # With overlap_frames the next frame's map may be ready while the post filter is
        # still busy with the last one: it waits (the post filter's `busy` rises only after a
        # frame's last pixel has left, so no pixel offered on `o` is ever withdrawn).
        # Without, the matcher does not take a frame while the post filter is busy (`hold`).
        held = post.busy if self._config.overlap_frames else 0
        m.d.comb += [
            o_ready.eq(self.o.ready),
            self.o.payload.eq(matcher.o.payload),
            self.o.valid.eq(matcher.o.valid & ~held),
            matcher.o.ready.eq(self.o.ready & ~held),
            self.histogram.payload.eq(post.histogram.payload),
            self.histogram.valid.eq(post.histogram.valid),
            self.result.eq(post.result),
            self.done.eq(post.done),
            self.ready.eq(matcher.ready),
            self.frame.eq(matcher.frame),
        ]
        for camera, extractor in self.extractors.items():
            m.submodules[f"{camera}_features"] = extractor
            wiring.connect(m, wiring.flipped(getattr(self, camera)), extractor.i)
            wiring.connect(m, extractor.o, getattr(matcher, camera))
        m.submodules.matcher = matcher
        m.submodules.post_filter = post
        m.d.comb += [
            # The post filter counts what leaves on `o`, as it leaves.
            post.i.valid.eq(matcher.o.valid & self.o.ready & ~held),
            post.i.payload.eq(matcher.o.payload),
            matcher.hold.eq(post.busy),
        ]
        return m
