"""The hardware flows: Verilog export (:mod:`.export`), synthesis, placement and routing on ECP5
and the ASIC gate count (:mod:`.synth`), the ULX3S bitstream (:mod:`.build`), formal checks of
the gateware's properties with SymbiYosys (:mod:`.formal`), and the helpers that find and run the
YoWASP tools (:mod:`.tools`)."""
