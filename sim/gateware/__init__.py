"""Running the gateware in simulators: the stimulus and codecs both simulators share
(:mod:`.stimulus`), the Amaranth simulator runs of single units (:mod:`.units`) and of the whole
core (:mod:`.core_runner`), the exported Verilog under Verilator with its C++ harnesses
(:mod:`.verilated`, ``harness/``), and the board top (:mod:`.board`).

Nothing is imported here, so that ``import trinocular.sim.gateware.verilated`` does not load the
Amaranth simulator."""
