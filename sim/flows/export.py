"""Verilog export of the stereo core or of one unit, through ``amaranth.back.verilog.convert``."""

import re

from amaranth.back import verilog
from amaranth.hdl import Const

from ...hdl.board import BoardTop
from ...hdl.core import StereoCore
from ...hdl.feature_extractor import FeatureExtractor
from ...hdl.gradient import Gradient
from ...hdl.line_buffer import LineBuffer
from ...hdl.matcher import Matcher
from ...hdl.post_filter import PostFilter
from ...hdl.segment_filter import SegmentFilter
from ...hdl.streaming_matcher import StreamingMatcher
from ...hdl.tables import gradient_table
from ...hdl.thinning import Thinning
from ...hdl.tracker import GapTracker

__all__ = ["UNITS", "make_unit", "ports_of", "to_verilog", "with_memory_files"]

#: ``--unit`` name → how to make that unit from a configuration.
UNITS = {
    "core": StereoCore,
    "feature_extractor": FeatureExtractor,
    "line_buffer": lambda c: LineBuffer(8, c.width, 2),
    "gradient": lambda c: Gradient(c.width, c.height, gradient_table(c)),
    "thinning": lambda c: Thinning(c.width, c.height, c.gradient_threshold),
    "segment_filter": lambda c: SegmentFilter(c.width, c.height, c.segment_min_pixels),
    "matcher": Matcher,
    # The streaming matcher (every disparity each cycle, no frame stores), on its own for now.
    "streaming_matcher": StreamingMatcher,
    "post_filter": PostFilter,
    # After the post filter, outside the core: the gap tracker (default TrackerParams).
    "tracker": GapTracker,
    # The board top with its camera ports (`trinocular build` adds the pins, or the test source).
    "board": BoardTop,
}


def make_unit(name, config):
    """The component ``name`` of :data:`UNITS` for ``config``."""
    return UNITS[name](config)


def ports_of(component):
    """The top-level port signals of a component, in signature order.

    The members of always-ready streams that are constants (their ``ready``) are left out: they
    are not wires.
    """
    ports = []
    for _, _, value in component.signature.flatten(component):
        value = value.as_value() if hasattr(value, "as_value") else value
        if not isinstance(value, Const):
            ports.append(value)
    return ports


def to_verilog(component, name, ports=None, platform=None):
    """Verilog text of ``component`` (elaborated for ``platform``) as a module called
    ``name``, plus ``clk`` and ``rst``."""
    return verilog.convert(component, name=name, platform=platform,
                           ports=ports_of(component) if ports is None else ports)


#: A memory as Yosys's Verilog writer gives one with initial contents: its declaration, then an
#: ``initial`` block that assigns every word, in address order, one statement a word.
_MEMORY = re.compile(
    r"^(?P<indent>[ \t]*)reg (?P<width>\[\d+:0\] )?(?P<name>\\\S+ |[A-Za-z_][\w$]*) "
    r"\[(?P<last>\d+):0\];\n"
    r"(?P=indent)initial begin\n"
    r"(?P<words>(?:(?P=indent)  (?P=name)\[\d+\] = \d+'h[0-9a-f]+;\n)+)"
    r"(?P=indent)end\n", re.M)
_WORD = re.compile(r"\[(\d+)\] = \d+'h([0-9a-f]+);")


def with_memory_files(text, prefix="memory"):
    """``text`` with each memory's initial contents read from a file (``$readmemh``) instead
    of written out word by word, and the files: ``(text, {file name: contents})``.

    The same memories with the same words: only the form changes. A simulator compiles the
    words of a file much faster than statements (Verilator: the three 16K-word gradient PROMs
    of a 256 × 256 core are 49 152 statements of C++ otherwise); the files are named
    ``{prefix}_{k}.hex`` in the order the memories appear and are read from the simulator's
    working folder. A memory whose words are not all there in address order is left as it is.
    """
    files = {}

    def to_file(match):
        words = _WORD.findall(match["words"])
        if [int(address) for address, _ in words] != list(range(int(match["last"]) + 1)):
            return match[0]
        name = f"{prefix}_{len(files)}.hex"
        files[name] = "".join(f"{digits}\n" for _, digits in words)
        indent = match["indent"]
        return (f"{indent}reg {match['width'] or ''}{match['name']} [{match['last']}:0];\n"
                f'{indent}initial $readmemh("{name}", {match["name"]});\n')

    return _MEMORY.sub(to_file, text), files
