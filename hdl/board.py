"""The board top: three camera ports (or the stored triplet), the stereo core, a UART result
line and the LEDs, independent of any particular board (:mod:`trinocular.hdl.ulx3s` puts it on
the ULX3S)."""

from amaranth.hdl import Module
from amaranth.lib import wiring
from amaranth.lib.wiring import In, Out

from .camera_port import MIN_PIXEL_DIVISOR, CameraPort, camera_signature
from .config import require_config
from .core import CAMERAS, StereoCore
from .result_line import ResultLine
from .triplet_source import TripletSource
from .uart import UARTTransmitter

__all__ = ["BoardTop", "LED_COUNT"]

#: LEDs driven: the nearest disparity's seven low bits and, on the last, `found`.
LED_COUNT = 8


class BoardTop(wiring.Component):
    """The stereo core with its camera ports and its result outputs.

    Each camera's parallel port goes through a :class:`~.camera_port.CameraPort` into the
    :class:`~.core.StereoCore`. With ``test_images``, a
    :class:`~.triplet_source.TripletSource` plays the three stored images instead (through the
    same camera ports), so the board shows a result without cameras; the choice is made when
    the design is built. The D / V / M map is not used (``o`` is always ready); after each
    frame the core takes, :class:`~.result_line.ResultLine` sends ``frame NNN: d DDD, CCCCC cm,
    PPPPP peaks`` (or ``frame NNN: no vehicle``, or ``frame NNN: camera fault``) over the UART,
    and the LEDs show the nearest disparity (LEDs 0–6, its low seven bits) and whether a
    vehicle was found (LED 7).

    Parameters
    ----------
    config : StereoConfig
    test_images : three 2-D uint8 arrays of the configuration's size, or None
        The stored triplet (left, centre, right); ``None`` for the camera ports.
    baud_divisor : int
        Clock cycles per UART bit (217: 115 200 baud at 25 MHz).
    pixel_divisor : int
        The test source's clock cycles per pixel (at least
        :data:`~.camera_port.MIN_PIXEL_DIVISOR`, even).

    Members
    -------
    left, center, right : In(:func:`~.camera_port.camera_signature`)
        The camera ports (only without ``test_images``).
    tx : Out(1)
        The UART line.
    leds : Out(8)

    Raises
    ------
    TypeError
        ``config`` is not a :class:`StereoConfig`; test images of another size.
    """

    def __init__(self, config, *, test_images=None, baud_divisor=217,
                 pixel_divisor=MIN_PIXEL_DIVISOR):
        self._config = require_config(config)
        if test_images is not None:
            shape = test_images[0].shape
            if shape != (config.height, config.width):
                raise TypeError(f"Test images must be {config.height} x {config.width} (height "
                                f"x width) like the configuration, not {shape[0]} x {shape[1]}")
        self.core = StereoCore(config)
        self.source = None
        if test_images is not None:
            self.source = TripletSource(test_images, pixel_divisor=pixel_divisor)
        self.uart = UARTTransmitter(baud_divisor)
        self.line = ResultLine(config)
        members = {"tx": Out(1), "leds": Out(LED_COUNT)}
        if self.source is None:
            members.update({name: In(camera_signature()) for name in CAMERAS})
        super().__init__(members)

    @property
    def config(self):
        return self._config

    def elaborate(self, platform):
        m = Module()
        core, line, uart = self.core, self.line, self.uart
        m.submodules.core = core
        m.submodules.result_line = line
        m.submodules.uart = uart
        if self.source is not None:
            m.submodules.source = self.source
        for name in CAMERAS:
            m.submodules[f"{name}_port"] = port = CameraPort()
            if self.source is None:
                wiring.connect(m, wiring.flipped(getattr(self, name)), port.pins)
            else:
                wiring.connect(m, getattr(self.source, name), port.pins)
            wiring.connect(m, port.o, getattr(core, name))
        m.d.comb += [
            core.o.ready.eq(1),
            line.result.eq(core.result),
            line.done.eq(core.done),
            line.fault.eq(core.fault),
            line.frame.eq(core.frame),
            self.tx.eq(uart.tx),
            self.leds.eq(core.result.nearest_disparity[:LED_COUNT - 1]),
            self.leds[LED_COUNT - 1].eq(core.result.found),
        ]
        wiring.connect(m, line.o, uart.i)
        return m
