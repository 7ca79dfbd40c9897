"""Running the external tools (Verilator, the yowasp FPGA tools): finding them, one step at a
time with progress on stderr and a log kept, one-line errors."""

import shutil
import subprocess
import sys
import time
from pathlib import Path

from .result import InputError

__all__ = ["find_tool", "reporter", "run_step"]


def find_tool(*names):
    """The first of ``names`` found beside the running interpreter (the venv's own) or on
    ``PATH``, in that order for each name; ``None`` if none is."""
    for name in names:
        for candidate in (str(Path(sys.executable).with_name(name)), shutil.which(name)):
            if candidate and Path(candidate).exists():
                return candidate
    return None


def reporter(prefix, quiet=False):
    """A function that prints ``prefix: message`` lines on stderr (or nothing, if ``quiet``)."""
    if quiet:
        return lambda message: None
    return lambda message: print(f"{prefix}: {message}", file=sys.stderr, flush=True)


def run_step(say, label, args, cwd, log):
    """Run one tool in ``cwd``, its output to ``cwd/log``; say when it starts and how long it
    took. A failure is an :class:`InputError` naming the log and the tool's last line."""
    say(f"{label} ...")
    start = time.monotonic()
    proc = subprocess.run(args, cwd=cwd, capture_output=True, text=True)
    (Path(cwd) / log).write_text(proc.stdout + proc.stderr)
    if proc.returncode != 0:
        tail = (proc.stderr or proc.stdout).strip().splitlines()[-1:] or ["no output"]
        raise InputError(f"{label} failed (exit {proc.returncode}): {tail[0]}; "
                         f"log in {Path(cwd) / log}")
    say(f"{label}: {time.monotonic() - start:.0f} s")
