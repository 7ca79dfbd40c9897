"""constraints/: the SDC names the core's real ports, constrains every one of them, and is Tcl
that evaluates (in Python's own Tcl interpreter, with the SDC commands recorded)."""

import re
import tkinter
from pathlib import Path

import pytest

from trinocular.hdl.core import StereoCore
from trinocular.sim.flows.export import to_verilog

from conftest import SMALL

SDC = Path(__file__).resolve().parents[1] / "constraints" / "trinocular_core.sdc"


@pytest.fixture(scope="module")
def core_ports():
    """``{port: direction}`` of the exported trinocular_core."""
    text = to_verilog(StereoCore(SMALL), "trinocular_core")
    body = text[text.index("module trinocular_core("):text.index("endmodule")]
    return {name: direction for direction, name in
            re.findall(r"^\s*(input|output)\s+(?:wire\s+|reg\s+)?(?:\[[^\]]+\]\s+)?(\w+);",
                       body, re.M)}


def evaluate_sdc():
    """Run the SDC in Tcl with get_ports / create_clock / set_*_delay recording their calls."""
    tcl = tkinter.Tcl()
    calls = []
    tcl.createcommand("get_ports", lambda *patterns: " ".join(
        p for pattern in patterns for p in tcl.splitlist(pattern)))
    tcl.createcommand("get_clocks", lambda name: name)
    for command in ("create_clock", "set_input_delay", "set_output_delay",
                    "set_clock_uncertainty"):
        tcl.createcommand(command, lambda *args, command=command: calls.append((command, args)))
    tcl.eval(SDC.read_text())
    return tcl, calls


def delayed(tcl, calls, command):
    """Port names given a -max and a -min delay by ``command``."""
    kinds = {}
    for name, args in calls:
        if name == command:
            ports = {p.removesuffix("[*]") for p in tcl.splitlist(args[-1])}
            kind = args[args.index("-clock") + 2]
            kinds.setdefault(kind, set()).update(ports)
    return kinds


def test_clock_is_the_core_clock_at_100_mhz():
    _, calls = evaluate_sdc()
    clocks = [args for name, args in calls if name == "create_clock"]
    assert clocks == [("-name", "clk", "-period", "10.0", "clk")]


def test_every_port_has_an_input_or_output_delay(core_ports):
    tcl, calls = evaluate_sdc()
    inputs = {p for p, d in core_ports.items() if d == "input"} - {"clk"}
    outputs = {p for p, d in core_ports.items() if d == "output"}
    in_delays = delayed(tcl, calls, "set_input_delay")
    out_delays = delayed(tcl, calls, "set_output_delay")
    assert in_delays["-max"] == in_delays["-min"] == inputs
    assert out_delays["-max"] == out_delays["-min"] == outputs
    # 40 % of the period outside the core on each side.
    assert {float(args[3]) for name, args in calls
            if name.endswith("_delay") and args[2] == "-max"} == {4.0}
