"""Formal properties the units state about themselves, in families.

A unit elaborated for formal verification (``platform == "formal"``, as Amaranth's own FIFOs
test) adds ``Assert`` statements of what its design relies on. They are grouped in
:data:`FAMILIES` so that a proof can take the properties that are inductive on their own
(``trinocular.sim.flows.formal``): :class:`FormalPlatform` names the families to state; the
plain string ``"formal"`` states them all.
"""

__all__ = ["FAMILIES", "FormalPlatform", "states"]

#: ``collisions``: a memory built without read-before-write emulation
#: (:data:`~trinocular.hdl.memories.NO_COLLISIONS`) never has a used read collide with a
#: write. ``counters``: counters declared with spare codes never reach them (the paper
#: matcher's frames in flight, the streaming matcher's head buffers).
FAMILIES = ("collisions", "counters")


class FormalPlatform(str):
    """The platform to elaborate with for a formal check of the property ``families`` (a
    subset of :data:`FAMILIES`). It equals ``"formal"``, so Amaranth's library components
    (``lib.fifo``) add their own formal assumptions too."""

    def __new__(cls, families=FAMILIES):
        unknown = sorted(set(families) - set(FAMILIES))
        if unknown:
            raise ValueError(f"unknown property families {unknown}; choose from {FAMILIES}")
        platform = super().__new__(cls, "formal")
        platform.families = frozenset(families)
        return platform


def states(platform, family):
    """Whether a unit elaborated for ``platform`` states the properties of ``family``."""
    return platform == "formal" and family in getattr(platform, "families", FAMILIES)
