"""The board top in software: the result line it must send, its stored triplet, and an Amaranth
simulation that decodes its UART."""

from ...hdl.board import BoardTop
from ..scenes.road import SceneSpec, render_scene
from .stimulus import simulate

__all__ = ["result_line", "stored_triplet", "decode_uart", "run_board", "TEST_DISTANCE_M"]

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
    if not isinstance(board, BoardTop) or board.source is None:
        raise TypeError("run_board needs a BoardTop with test images")
    text = []
    leds = []

    async def receiver(ctx):
        await decode_uart(ctx, board.tx, board.uart.divisor, text, lines=lines)
        leds.append(ctx.get(board.leds))

    simulate(board, receiver, vcd=vcd)
    return "".join(text), leds[0]
