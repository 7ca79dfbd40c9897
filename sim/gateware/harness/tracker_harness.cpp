// Verilator harness for the gap tracker (trinocular_tracker): feeds its per-frame inputs with
// the idle cycles the Python side chose and writes every output back.
//
//   tracker_harness INPUT OUTPUT
//
// INPUT (little-endian): u32 magic 'TRK1', u32 count, then count × (u64 i__payload, u8 idle
//   cycles before it).
// OUTPUT: count × (u64 o__payload, u64 cycles from the input's handshake to the output).
// Values are sampled as in the Amaranth testbenches: inputs set, logic settled, before the
// rising edge.

#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <vector>
#include "Vtrinocular_tracker.h"
#include "verilated.h"
#include "harness_io.h"

int main(int argc, char **argv) {
    if (argc != 3) die("usage: tracker_harness INPUT OUTPUT");
    FILE *in = std::fopen(argv[1], "rb");
    if (!in) die("cannot open input");
    if (get<uint32_t>(in) != 0x314b5254) die("bad magic");
    const size_t count = get<uint32_t>(in);
    std::vector<uint64_t> inputs(count);
    std::vector<uint8_t> idle(count);
    for (size_t k = 0; k < count; ++k) { inputs[k] = get<uint64_t>(in); idle[k] = get<uint8_t>(in); }
    std::fclose(in);

    Verilated::commandArgs(argc, argv);
    Vtrinocular_tracker top;
    std::vector<uint64_t> outputs, latencies, taken;
    reset(top);
    size_t next = 0;
    unsigned wait = count ? idle[0] : 0;
    // Each input's idle cycles, its handshake and output (61 cycles with 18-bit gains), and
    // a margin.
    uint64_t max_cycles = 1000;
    for (size_t k = 0; k < count; ++k) max_cycles += idle[k] + 100;
    for (uint64_t cycle = 0; cycle < max_cycles && outputs.size() < count; ++cycle) {
        const bool valid = next < count && wait == 0;
        top.PORT(i, valid) = valid;
        top.PORT(i, payload) = valid ? inputs[next] : 0;
        top.clk = 0;    // the falling edge has no logic: one evaluation settles both
        top.eval();
        const bool handshake = valid && top.PORT(i, ready);
        if (handshake) taken.push_back(cycle);
        if (top.PORT(o, valid)) {
            if (outputs.size() >= taken.size()) die("an output before its input");
            latencies.push_back(cycle - taken[outputs.size()]);
            outputs.push_back(top.PORT(o, payload));
        }
        top.clk = 1;
        top.eval();
        if (next < count) {
            if (wait) --wait;
            else if (handshake && ++next < count) wait = idle[next];
        }
    }
    if (outputs.size() != count) die("no output for every input");

    FILE *out = std::fopen(argv[2], "wb");
    if (!out) die("cannot open output");
    for (size_t k = 0; k < count; ++k) {
        std::fwrite(&outputs[k], sizeof outputs[k], 1, out);
        std::fwrite(&latencies[k], sizeof latencies[k], 1, out);
    }
    if (std::fclose(out) != 0) die("cannot write output");
    return 0;
}
