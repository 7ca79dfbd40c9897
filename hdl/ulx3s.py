"""The board top on the ULX3S (ECP5-85F): pins of the three camera ports, the UART and the LEDs.

The cameras sit on the GPIO connector (``gpio`` 0 of amaranth-boards: the J1/J2 headers' pins
``0+``, ``0-``, ``1+`` … in that order), eleven pins each: ``pclk``, ``fv``, ``lv``, then
``data[0] … data[7]``; left camera first. ``constraints/ulx3s.lpf`` is the resulting pin
assignment (a test checks that it is what the build writes).
"""

from amaranth.build import Attrs, Pins, Resource, Subsignal
from amaranth.hdl import Elaboratable, Module
from amaranth.lib import io
from amaranth_boards.ulx3s import ULX3S_85F_Platform

from .board import LED_COUNT
from .core import CAMERAS

__all__ = ["ULX3SPlatform", "ULX3STop", "camera_resources", "CLOCK_HZ", "BAUD"]

#: The board's oscillator (the design's clock).
CLOCK_HZ = 25_000_000
#: Speed of the result line over the FTDI USB serial port.
BAUD = 115_200

_GPIO = [f"{pair}{side}" for pair in range(28) for side in "+-"]
_PINS_PER_CAMERA = 11


def camera_resources():
    """The three camera ports as amaranth-boards resources ``camera`` 0 (left) … 2 (right)."""
    resources = []
    for number in range(len(CAMERAS)):
        pins = _GPIO[number * _PINS_PER_CAMERA:(number + 1) * _PINS_PER_CAMERA]

        def pin(names):
            return Pins(" ".join(names), dir="i", conn=("gpio", 0))

        resources.append(Resource(
            "camera", number,
            Subsignal("pclk", pin(pins[0:1])),
            Subsignal("fv", pin(pins[1:2])),
            Subsignal("lv", pin(pins[2:3])),
            Subsignal("data", pin(pins[3:11])),
            Attrs(IO_TYPE="LVCMOS33", PULLMODE="DOWN"),
        ))
    return resources


class ULX3SPlatform(ULX3S_85F_Platform):
    """The ULX3S 85F with the camera ports added, and the FIRE 1 button (``button_fire`` 0) as
    the design's reset: pressed, it resets the core, which then takes the next frame that
    starts (:class:`~.core.StereoCore`). Programming the board is left to the user's tool
    (``openFPGALoader -b ulx3s trinocular_ulx3s.bit``), so it is not required here."""

    default_rst = "button_fire"

    def __init__(self):
        super().__init__()
        self.add_resources(camera_resources())

    @property
    def required_tools(self):
        return [tool for tool in super().required_tools if tool != "openFPGALoader"]


class ULX3STop(Elaboratable):
    """A :class:`~.board.BoardTop` on the ULX3S: its ``tx`` on the FTDI serial port, its LEDs on
    the eight user LEDs, its camera ports (if it has them) on :func:`camera_resources`; the
    design runs on the 25 MHz oscillator."""

    def __init__(self, board):
        self.board = board

    def elaborate(self, platform):
        m = Module()
        board = self.board
        m.submodules.board = board
        m.submodules.tx = tx = io.Buffer("o", platform.request("uart", 0, dir="-").tx)
        m.d.comb += tx.o.eq(board.tx)
        for k in range(LED_COUNT):
            m.submodules[f"led_{k}"] = led = io.Buffer("o", platform.request("led", k, dir="-"))
            m.d.comb += led.o.eq(board.leds[k])
        if board.source is None:
            for number, name in enumerate(CAMERAS):
                camera = platform.request("camera", number, dir="-")
                pins = getattr(board, name)
                for pin in ("pclk", "fv", "lv", "data"):
                    m.submodules[f"{name}_{pin}"] = buffer = io.Buffer("i", getattr(camera, pin))
                    m.d.comb += getattr(pins, pin).eq(buffer.i)
        return m
