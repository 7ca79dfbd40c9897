"""Each frame's result as a line of text, for the board top's UART."""

from typing import NamedTuple

from amaranth.hdl import Array, Module, Mux, Signal
from amaranth.lib import data, memory, stream, wiring
from amaranth.lib.wiring import In, Out

from .config import require_config
from .matcher import FRAME_BITS
from .post_filter import result_layout
from .tables import DISTANCE_BITS
from .tracker import SPEED_BITS
from .ttc import TTC_MAX_DS, ttc_layout

__all__ = ["ResultLine", "KINDS", "Number", "field_digits", "line_program"]

#: The numbers a line can show, in the order of their field index. ``nearest_disparity`` is the
#: whole pixels of the peak, ``half_pixel`` its tenths with ``half_disparities`` (0 or 5);
#: ``camera`` the sensor a ``sensor`` line is about; ``closing_speed`` the tracker's closing
#: speed in cm/s (its magnitude, with a sign) and ``ttc`` its time to collision in tenths of a
#: second, each *absent* (printed as dashes) while there is none.
FIELDS = ("frame", "nearest_disparity", "distance_cm", "peak_count", "half_pixel", "camera",
          "closing_speed", "ttc")


def field_digits(config):
    """Decimal digits of each field, enough for its largest value (leading zeros kept)."""
    return {
        "frame": len(str((1 << FRAME_BITS) - 1)),
        "nearest_disparity": len(str(config.max_disparity)),
        "distance_cm": len(str((1 << DISTANCE_BITS) - 1)),
        "peak_count": len(str(config.width * config.height)),
        "half_pixel": 1,
        "camera": 1,
        "closing_speed": len(str(1 << (SPEED_BITS - 1))),
        "ttc": len(str(TTC_MAX_DS)),
    }


class Number(NamedTuple):
    """A number token: ``field``'s value in ``digits`` decimal digits (leading zeros kept),
    with a point before the last ``decimals`` of them and, if ``sign``, a ``+`` or ``-`` first.
    An absent value prints ``-`` for its sign and every digit (the point stays)."""

    field: str
    digits: int
    decimals: int = 0
    sign: bool = False


#: The kinds of line, in the order of their programs.
KINDS = ("found", "none", "fault", "sensor")


def line_program(config, kind):
    """The line of ``kind`` (one of :data:`KINDS`) as tokens: characters, and :class:`Number`.

    With a vehicle (``found``), at the defaults (Dmax 96, 256 × 256): ``frame 001: d 42, 00457
    cm, 00567 peaks, +00123 cm/s, ttc 03.7 s`` (``d 42.5`` or ``d 42.0`` with
    ``half_disparities``); without (``none``): ``frame 001: no vehicle, +00123 cm/s, ttc 03.7
    s``; for a frame a camera spoilt (``fault``): ``frame 001: camera fault, +00123 cm/s, ttc
    03.7 s``; for a sensor whose set-up failed (``sensor``): ``camera 1: set-up failed``; each
    ends in CR LF. The frame number is the core's, modulo 256 (``frame 000`` follows ``frame
    255``). The closing speed (cm/s, ``+`` closing) and the time to collision (seconds) are the
    tracker's after the frame: ``------ cm/s`` before a track has a speed, ``ttc --.- s``
    without a time to collision.
    """
    digits = field_digits(config)

    def number(field, **kwargs):
        return [Number(field, digits[field], **kwargs)]

    if kind == "sensor":
        return list("camera ") + number("camera") + list(": set-up failed\r\n")
    tokens = list("frame ") + number("frame") + list(": ")
    if kind == "found":
        tokens += list("d ") + number("nearest_disparity")
        if config.half_disparities:
            tokens += list(".") + number("half_pixel")
        tokens += (list(", ") +
                   number("distance_cm") + list(" cm, ") + number("peak_count") +
                   list(" peaks"))
    else:
        tokens += list({"none": "no vehicle", "fault": "camera fault"}[kind])
    tokens += (list(", ") + number("closing_speed", sign=True) + list(" cm/s, ttc ") +
               number("ttc", decimals=1) + list(" s"))
    return tokens + list("\r\n")


class ResultLine(wiring.Component):
    """Formats the post filter's result and the tracker's state as a line of text
    (:func:`line_program`).

    At ``done`` the result, the frame number and the track are latched and the line leaves on
    ``o``, one character per transfer; numbers are converted to decimal digit by digit (by
    repeated subtraction of powers of ten: at most ten cycles a digit). A ``done`` that comes
    while a line is still leaving is not reported (the lines carry the frame number, so a
    reader sees which frames were left out).

    Parameters
    ----------
    config : StereoConfig

    Members
    -------
    result : In(:func:`~.post_filter.result_layout`)
    done : In(1)
        ``result`` has just been updated.
    fault : In(1)
        With ``done``: the frame was spoilt by a camera (:attr:`.core.StereoCore.fault`).
    frame : In(8)
        The number of the frame the result is of.
    track : In(:func:`~.ttc.ttc_layout`)
        With ``done``: the tracker's state after the frame; the line shows
        ``closing_speed_cms`` if ``speed_valid`` and ``ttc_ds`` if ``ttc_valid``.
    sensor_fault : In(1)
        Send the line of the sensor ``camera`` whose set-up failed; held until taken.
    camera : In(2)
        The sensor (0 … 2) of that line.
    sensor_taken : Out(1)
        ``sensor_fault`` is taken in this cycle (the unit is idle and no ``done`` comes).
    o : Out(stream of 8-bit characters)
    busy : Out(1)
        A line is leaving.
    """

    def __init__(self, config):
        self._config = require_config(config)
        super().__init__({
            "result": In(result_layout(config)),
            "done": In(1),
            "fault": In(1),
            "frame": In(FRAME_BITS),
            "track": In(ttc_layout()),
            "sensor_fault": In(1),
            "camera": In(2),
            "sensor_taken": Out(1),
            "o": Out(stream.Signature(8)),
            "busy": Out(1),
        })

    def elaborate(self, platform):
        m = Module()
        c = self._config
        widest = max(field_digits(c).values())
        op = data.StructLayout({"char": 8, "field": range(len(FIELDS)),
                                "digits": range(widest + 1), "decimals": 1, "is_number": 1,
                                "is_sign": 1, "end": 1})

        def encode(token):
            if isinstance(token, Number):
                assert token.decimals in (0, 1), token
                number = {"field": FIELDS.index(token.field), "digits": token.digits,
                          "decimals": token.decimals, "is_number": 1}
                return [{"field": number["field"], "is_sign": 1}] * token.sign + [number]
            return [{"char": ord(token)}]

        start, words = {}, []
        for kind in KINDS:
            start[kind] = len(words)
            words += [w for t in line_program(c, kind) for w in encode(t)] + [{"end": 1}]
        m.submodules.program = program = memory.Memory(shape=op, depth=len(words), init=words)
        fetch = program.read_port(domain="comb")

        values = [Signal(range(max(c.width * c.height, (1 << DISTANCE_BITS) - 1) + 1),
                         name=f"value_{f}") for f in FIELDS]
        # Absent fields print dashes; a signed field's sign.
        absent = {f: Signal(name=f"absent_{f}") for f in ("closing_speed", "ttc")}
        negative = Signal()
        absents = Array(absent.get(f, 0) for f in FIELDS)
        pc = Signal(range(len(words)))
        m.d.comb += fetch.addr.eq(pc)
        value = Signal.like(values[0])       # the number being converted
        blank = Signal()                     # ... absent: dashes
        place = Signal(range(widest))        # the digit's power of ten
        digit = Signal(range(10))
        powers = [10 ** k for k in range(widest)]
        power = Signal(range(powers[-1] + 1))
        point = Signal()                     # a point before the last digit
        m.d.comb += power.eq(Array(powers)[place])
        dash, plus, minus = ord("-"), ord("+"), ord("-")
        sign = Mux(absents[fetch.data.field] | negative, minus, plus)

        with m.FSM():
            with m.State("IDLE"):
                with m.If(self.done):
                    speed = self.track.closing_speed_cms
                    m.d.sync += [
                        values[0].eq(self.frame),
                        values[2].eq(self.result.distance_cm),
                        values[3].eq(self.result.peak_count),
                        values[6].eq(Mux(speed < 0, -speed, speed)),
                        values[7].eq(self.track.ttc_ds),
                        negative.eq(speed < 0),
                        absent["closing_speed"].eq(~self.track.speed_valid),
                        absent["ttc"].eq(~self.track.ttc_valid),
                        pc.eq(Mux(self.fault, start["fault"],
                                  Mux(self.result.found, start["found"], start["none"]))),
                    ]
                    step = self.result.nearest_disparity
                    if c.half_disparities:       # steps of half a pixel: d.0 or d.5
                        m.d.sync += [values[1].eq(step >> 1), values[4].eq(Mux(step[0], 5, 0))]
                    else:
                        m.d.sync += values[1].eq(step)
                    m.next = "TOKEN"
                with m.Elif(self.sensor_fault):
                    m.d.comb += self.sensor_taken.eq(1)
                    m.d.sync += [values[5].eq(self.camera), pc.eq(start["sensor"])]
                    m.next = "TOKEN"
            with m.State("TOKEN"):
                m.d.comb += self.busy.eq(1)
                with m.If(fetch.data.end):
                    m.next = "IDLE"
                with m.Elif(fetch.data.is_number):
                    m.d.sync += [value.eq(Array(values)[fetch.data.field]),
                                 blank.eq(absents[fetch.data.field]),
                                 point.eq(fetch.data.decimals),
                                 place.eq(fetch.data.digits - 1), digit.eq(0)]
                    m.next = "DIGIT"
                with m.Else():
                    m.d.comb += [self.o.valid.eq(1),
                                 self.o.payload.eq(Mux(fetch.data.is_sign, sign,
                                                       fetch.data.char))]
                    with m.If(self.o.ready):
                        m.d.sync += pc.eq(pc + 1)
            with m.State("DIGIT"):
                m.d.comb += self.busy.eq(1)
                with m.If(~blank & (value >= power)):
                    m.d.sync += [value.eq(value - power), digit.eq(digit + 1)]
                with m.Else():
                    m.d.comb += [self.o.valid.eq(1),
                                 self.o.payload.eq(Mux(blank, dash, ord("0") + digit))]
                    with m.If(self.o.ready):
                        m.d.sync += [digit.eq(0), place.eq(place - 1)]
                        with m.If(place == 0):
                            m.d.sync += pc.eq(pc + 1)
                            m.next = "TOKEN"
                        with m.Elif(point & (place == 1)):
                            m.next = "POINT"
            with m.State("POINT"):
                m.d.comb += [self.busy.eq(1), self.o.valid.eq(1), self.o.payload.eq(ord("."))]
                with m.If(self.o.ready):
                    m.next = "DIGIT"
        return m
