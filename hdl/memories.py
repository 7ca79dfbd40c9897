"""Block RAM reads without read-before-write emulation, and a simulation check of the premise.

A memory that never reads a word in the cycle it is written can tell Yosys so
(``no_rw_check``): a read that collides with a write is then undefined, and Yosys need not
emulate read-before-write across the block RAM's two ports (a registered copy of the write, an
address comparator and a multiplexer between the block RAM and its first flip-flop, the
critical path of the keep-up configuration). The attribute applies where Yosys merges a
flip-flop into an asynchronous read port (``memory_dff``), so those reads are asynchronous
ports into explicit data registers.

The premise is a claim about the design, which simulation would not catch broken: the
simulators return the old word on a collision, as the emulation did. With
:data:`poison_collisions` set (the tests do, ``tests/test_collisions.py``), a register that
takes a colliding read takes the word inverted instead, so that any collision whose data is
used shows in the outputs, which are compared with the model's.

Elaborated for a formal check, every such read also states the premise as an assertion
(:func:`assert_no_collision`) for SymbiYosys (``tests/test_formal.py``): proven for the line
buffers; the frame stores' is checked for a bound from reset (docs/gateware.md, Formal
properties).
"""

from amaranth.hdl import Assert, Mux, Value

from .formal import states

__all__ = ["NO_COLLISIONS", "assert_no_collision", "poison_collisions", "read_value"]

#: The attributes of a memory whose reads never collide with its writes.
NO_COLLISIONS = {"no_rw_check": 1}

#: Tests only: colliding reads give the inverted word (read at elaboration).
poison_collisions = False


def read_value(read_port, write_port):
    """What a register takes from the asynchronous ``read_port``: its data, or, with
    :data:`poison_collisions` and ``write_port`` writing the same address this cycle, the data
    inverted."""
    data = Value.cast(read_port.data)
    if not poison_collisions:
        return data
    return Mux(_collides(read_port, write_port), ~data, data)


def assert_no_collision(m, platform, read_port, write_port, used):
    """For a formal check of the ``collisions`` family (:func:`~.formal.states`) only: assert
    that ``read_port`` does not read the word ``write_port`` writes in any cycle in which the
    read's data is ``used`` (taken into its register) — the premise of
    :data:`NO_COLLISIONS`."""
    if states(platform, "collisions"):
        m.d.comb += Assert(~(used & _collides(read_port, write_port)),
                           "a used read collides with a write")


def _collides(read_port, write_port):
    """``write_port`` writes, in this cycle, the address ``read_port`` reads."""
    return (write_port.en != 0) & (write_port.addr == read_port.addr)
