"""Write constraints/ulx3s.lpf: the ULX3S pin assignment of the board top with camera ports, as
`trinocular build --source cameras` writes it (tests/test_board.py checks that the two agree).

    python scripts/write_pin_constraints.py
"""

from pathlib import Path

from trinocular.hdl.config import StereoConfig
from trinocular.sim.flows.build import pin_constraints

HEADER = """\
# ULX3S (LFE5U-85F, CABGA381) pins of the trinocular board top with three camera ports.
# Written by scripts/write_pin_constraints.py from trinocular.hdl.ulx3s (the same constraints
# `trinocular build --board ulx3s --source cameras` puts in build/trinocular_ulx3s.lpf).
# Cameras on the GPIO header (amaranth-boards connector gpio 0, pins 0+ 0- 1+ ...), eleven pins
# each: pclk, fv (frame valid / VSYNC), lv (line valid / HREF), data[0..7]; camera_0 is the
# left camera, camera_1 the centre, camera_2 the right. The result line leaves on uart_0 tx
# (the FTDI USB serial port, 115200 8N1); led_0..6 show the nearest disparity, led_7 `found`;
# button_fire_0 (FIRE 1) resets the design.
"""


def main():
    out = Path(__file__).resolve().parents[1] / "constraints" / "ulx3s.lpf"
    # The pins do not depend on the configuration; a small one elaborates quickly.
    body = pin_constraints(StereoConfig(width=32, height=24, max_disparity=8))
    out.write_text(HEADER + body.strip() + "\n")
    print(f"wrote {out}")


if __name__ == "__main__":
    main()
