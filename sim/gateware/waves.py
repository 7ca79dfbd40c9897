"""Waveforms of the Verilated core: which scopes a traced run dumps, and the GTKWave save file.

A traced build of the harness (:func:`trinocular.sim.gateware.verilated.build` with ``trace``)
dumps the ports of the probe (the core's and its feature taps) and the signals of every unit
down to the units' own parts (``core.matcher.admission``, ``core.left_features.gradient``; not
their line buffers and raster trackers), under the names of the exported Verilog, which are
Amaranth's: ``TOP.trinocular_probe.core.matcher.<signal>``. The save file groups them as the
Amaranth simulator's does (cameras, feature taps, result) and then one closed group per unit
with its named signals; the names and widths are read from the Verilog the build compiled,
so the file fits VCD and FST alike.
"""

import re
from pathlib import Path

__all__ = ["TRACED_DEPTH", "hide_temporaries", "verilog_signals", "dump_scopes",
           "write_save_file"]

#: Units nested this deep below the probe (``core.matcher.admission``: 3) have their signals
#: dumped; deeper ones (line buffers, raster trackers) do not (they would double the file).
TRACED_DEPTH = 3
#: The probe's ports in the save file's first groups, by name.
_GROUPS = (
    ("cameras", re.compile(r"(left|center|right)__(valid|payload)$")),
    ("feature taps", re.compile(r"(left|center|right)_(gradient|edges|segments)__")),
    ("result", re.compile(r"(o|histogram)__|result$|done$|fault$|latest$|errors$|ready$|"
                          r"frame$")),
)
_MODULE = re.compile(r"^module\s+\\?(\S+?)\s*\(")
_DECLARATION = re.compile(r"^\s+(?:reg|wire)\s+(?:\[(\d+):(\d+)\]\s+)?\\?([^\s\[;=]+)\s*(=[^;]*)?;")


def hide_temporaries(text):
    """``text`` (Verilog from Amaranth) with the temporaries' names (``\\$12``, Yosys's
    ``\\$auto$…``) begun with ``_``, which Verilator leaves out of a trace: they are most
    of a waveform's size and mean nothing to a reader."""
    return text.replace("\\$", "\\_$")


def verilog_signals(text):
    """``{module: [(name, width)]}`` of the named signals each module of ``text`` declares
    (``reg`` or ``wire``; not memories, nor Yosys's and Amaranth's temporaries)."""
    modules, current = {}, None
    for line in text.splitlines():
        found = _MODULE.match(line)
        if found:
            current = modules.setdefault(found.group(1), [])
            continue
        declared = _DECLARATION.match(line)
        if current is None or not declared:
            continue
        high, low, name, _ = declared.groups()
        if "$" in name or name.startswith("_"):
            continue
        current.append((name, 1 if high is None else int(high) - int(low) + 1))
    return modules


def _dumped(modules, top):
    """The modules of ``modules`` (module names of the Verilog, ``top.core.matcher``) whose
    signals a traced run dumps: ``top`` and those at most :data:`TRACED_DEPTH` below it."""
    return [name for name in modules
            if name == top or (name.startswith(f"{top}.") and name.count(".") <= TRACED_DEPTH)]


def dump_scopes(modules, top):
    """The harness's ``LEVEL:SCOPE`` arguments: each dumped module's own signals."""
    return [f"1:TOP.{name}" for name in _dumped(modules, top)]


def _trace_name(scope, name, width):
    return f"TOP.{scope}.{name}" + (f"[{width - 1}:0]" if width > 1 else "")


def write_save_file(wave, modules, top):
    """Write the GTKWave save file of ``wave`` (a VCD or FST of the harness) beside it: the
    probe's ports in groups, then each dumped unit's signals in a closed group of its own.
    Returns the save file's path."""
    from vcd.gtkw import GTKWSave

    wave = Path(wave)
    path = wave.with_suffix(".gtkw")
    ports = dict(modules[top])
    with open(path, "w") as f:
        save = GTKWSave(f)
        save.comment("written by trinocular (trinocular.sim.gateware.waves)")
        save.dumpfile(str(wave))
        save.savefile(str(path))
        save.treeopen(f"TOP.{top}")
        for group, pattern in _GROUPS:
            with save.group(group):
                for name, width in ports.items():
                    if pattern.match(name):
                        save.trace(_trace_name(top, name, width),
                                   datafmt="bin" if width == 1 else "hex")
        for scope in _dumped(modules, top):
            if scope == top:
                continue
            with save.group(scope[len(top) + 1:], closed=True):
                for name, width in modules[scope]:
                    save.trace(_trace_name(scope, name, width),
                               datafmt="bin" if width == 1 else "hex")
    return path
