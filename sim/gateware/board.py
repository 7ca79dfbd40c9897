"""The board top in software: the result line it must send, its stored triplet, and an Amaranth
simulation that decodes its UART."""

from dataclasses import dataclass

from ...hdl.board import DEFAULT_FPS, DEFAULT_TTC_WARNING_S, BoardTop, frames_elapsed
from ...hdl.tracker import TrackerParams
from ..analysis.track import FixedTracker, time_to_collision_ds, ttc_warning
from ..scenes.road import SceneSpec, render_scene
from .stimulus import simulate

__all__ = ["result_line", "BoardTracker", "BoardTrack", "stored_triplet", "decode_uart",
           "run_board", "watch_board", "TEST_DISTANCE_M"]

#: Distance of the lead vehicle in the stored test triplet.
TEST_DISTANCE_M = 20.0


def result_line(config, frame, peak, distance_cm, fault=False, speed_cms=None, ttc_ds=None):
    """The line the board sends for a frame: the specification of
    :class:`~trinocular.hdl.result_line.ResultLine` (fields zero-padded to their widest value).

    ``peak`` is the model's :class:`~trinocular.sim.model.PeakResult`; ``distance_cm`` the
    distance table's entry for its disparity; ``fault``, the core flagged the frame spoilt;
    ``speed_cms`` and ``ttc_ds`` the tracker's closing speed (cm/s) and time to collision
    (tenths of a second) after the frame, ``None`` while there is none
    (:class:`BoardTracker` gives them).
    """
    d_digits = len(str(config.max_disparity))
    p_digits = len(str(config.width * config.height))
    speed = "------" if speed_cms is None else f"{speed_cms:+06d}"
    ttc = "--.-" if ttc_ds is None else f"{ttc_ds // 10:02d}.{ttc_ds % 10}"
    track = f", {speed} cm/s, ttc {ttc} s\r\n"
    if fault:
        return f"frame {frame:03d}: camera fault{track}"
    if not peak.found:
        return f"frame {frame:03d}: no vehicle{track}"
    d = f"{peak.disparity:0{d_digits}d}"
    if config.half_disparities:          # the peak is a step of half a pixel
        d = f"{peak.disparity // 2:0{d_digits}d}.{5 * (peak.disparity % 2)}"
    return (f"frame {frame:03d}: d {d}, {distance_cm:05d} cm, "
            f"{peak.peak_count:0{p_digits}d} peaks{track}")


@dataclass(frozen=True)
class BoardTrack:
    """The board's tracker after a frame: the :class:`FixedTracker`'s outputs, the closing
    speed (cm/s) and time to collision (tenths of a second) the line shows (``None`` while
    there is none), and LED 6's warning."""

    outputs: dict
    speed_cms: int | None
    ttc_ds: int | None
    warning: bool


class BoardTracker:
    """The board's tracker and time to collision in software, fed as
    :class:`~trinocular.hdl.board.BoardTop` feeds its :class:`~trinocular.hdl.tracker.GapTracker`:
    one :meth:`update` per frame the core reports, ``elapsed`` from the frame numbers
    (:func:`~trinocular.hdl.board.frames_elapsed`)."""

    def __init__(self, config, fps=DEFAULT_FPS, ttc_warning_s=DEFAULT_TTC_WARNING_S):
        self.params = TrackerParams(fps=fps)
        self.tracker = FixedTracker(config, self.params)
        self.warning_s = ttc_warning_s
        self.last = 0

    def update(self, frame, peak, distance_cm, fault=False):
        """Take the core's result of frame number ``frame`` (``peak`` the model's
        :class:`~trinocular.sim.model.PeakResult`, ``distance_cm`` the table's entry for its
        disparity); returns the :class:`BoardTrack` after it."""
        found = bool(peak.found) and not fault
        elapsed, self.last = frames_elapsed(frame, self.last), frame
        outputs, _ = self.tracker.update(found, fault, peak.disparity if found else 0,
                                         distance_cm if found else 0, elapsed)
        ttc = time_to_collision_ds(outputs, self.params)
        return BoardTrack(outputs, outputs["closing_speed_cms"] if outputs["speed_valid"]
                          else None, ttc, ttc_warning(ttc, self.warning_s))


def stored_triplet(config, distance_m=TEST_DISTANCE_M):
    """The synthetic triplet the board's test source plays: a lead vehicle ``distance_m``
    ahead in daylight (seed 0). Returns ``(left, center, right)``."""
    scene = render_scene(config, SceneSpec(lead_distance_m=distance_m))
    return scene.left, scene.center, scene.right


async def decode_uart(ctx, tx, divisor, out, *, lines):
    """Testbench: read 8N1 characters from ``tx`` (``divisor`` cycles a bit) into the list
    ``out`` until ``lines`` line feeds have arrived; checks every stop bit."""
    while out.count("\n") < lines:
        # `until` samples before the clock edge: it returns one cycle into the start bit.
        await ctx.tick().until(tx == 0)
        if divisor // 2 > 1:
            await ctx.tick().repeat(divisor // 2 - 1)  # to the middle of the start bit
        assert ctx.get(tx) == 0, "start bit too short"
        byte = 0
        for bit in range(8):
            await ctx.tick().repeat(divisor)
            byte |= ctx.get(tx) << bit
        await ctx.tick().repeat(divisor)
        assert ctx.get(tx) == 1, "missing stop bit"
        out.append(chr(byte))


def run_board(board, *, lines=1, vcd=None):
    """Simulate a :class:`~trinocular.hdl.board.BoardTop` (with its test source) until it has
    sent ``lines`` lines; return ``(text, leds)``: the characters and the LEDs at the end."""
    run = watch_board(board, lines=lines, vcd=vcd)
    return "".join(run["lines"]), run["leds"][-1]


def watch_board(board, *, lines=1, vcd=None):
    """:func:`run_board`, with more to see: a dict of ``lines`` (each line's text), ``leds``
    (the LEDs as each line's stop bit ends) and ``reported`` (``(frame, fault)`` of each
    result the core reported, in order, from its ``done``)."""
    if not isinstance(board, BoardTop) or board.source is None:
        raise TypeError("run_board needs a BoardTop with test images")
    text, leds, reported = [], [], []

    async def receiver(ctx):
        while text.count("\n") < lines:
            await decode_uart(ctx, board.tx, board.uart.divisor, text, lines=text.count("\n") + 1)
            leds.append(ctx.get(board.leds))

    async def results(ctx):              # woken only when `done` changes
        async for done, frame, fault in ctx.changed(board.core.done).sample(
                board.core.frame, board.core.fault):
            if done:
                reported.append((frame, bool(fault)))

    simulate(board, receiver, vcd=vcd, background=[results])
    return {"lines": "".join(text).splitlines(keepends=True), "leds": leds,
            "reported": reported}
