# Timing constraints of the stereo core alone (Verilog module trinocular_core, as written by
# `trinocular verilog`), for flows that read SDC: ASIC (OpenROAD / OpenSTA, Design Compiler,
# Genus) and FPGA (Vivado, Quartus, Libero, Radiant). nextpnr does not read SDC: for it,
# `trinocular synth --freq` sets the same clock.
#
# The core's clock is the pixel clock: each camera delivers at most one pixel per clock, launched
# by the same clock edge (a camera with its own pixel clock needs a synchroniser or a FIFO in
# front, as the board top's camera ports have). Every other port is synchronous to clk; `rst`
# is a synchronous reset. Inputs may use 40 % of the period outside the core and outputs leave
# 40 % to the logic they drive, so a block placed beside the core meets timing without
# retiming; tighten or relax io_budget to the neighbours you have. Every output leaves from a
# flip-flop (no path runs from an input to an output without one: tests/test_netlist.py), so
# each I/O path is one register-to-port or port-to-register path.

set period 10.0          ;# ns: 100 MHz, the target `trinocular synth` reports against
set io_budget 0.4        ;# fraction of the period spent outside the core on each I/O path

create_clock -name clk -period $period [get_ports clk]
set_clock_uncertainty 0.2 [get_clocks clk]

# Inputs: the three camera streams, the map stream's back-pressure and the reset.
set core_inputs [get_ports {left__valid left__payload[*] center__valid center__payload[*] \
                            right__valid right__payload[*] o__ready rst}]
set_input_delay -clock clk -max [expr {$io_budget * $period}] $core_inputs
set_input_delay -clock clk -min 0.0 $core_inputs

# Outputs: the D / V / M map stream, the histogram stream, the result and its strobes, the
# last good result and the error pulses.
set core_outputs [get_ports {o__valid o__payload[*] histogram__valid histogram__payload[*] \
                             result[*] done fault latest[*] errors[*] ready frame[*]}]
set_output_delay -clock clk -max [expr {$io_budget * $period}] $core_outputs
set_output_delay -clock clk -min 0.0 $core_outputs
