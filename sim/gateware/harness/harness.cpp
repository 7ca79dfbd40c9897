// Verilator harness for the trinocular stereo core (with its feature taps): streams the three
// camera images in with the gap patterns the Python side chose, holds the map stream's ready low
// on the cycles the stall pattern says, and writes every output back. One frame per run.
//
//   harness INPUT OUTPUT [TRACE FROM CYCLES [LEVEL:SCOPE ...]]
//
// A build with tracing (verilator --trace or --trace-fst) writes the waveform of cycles
// FROM … FROM + CYCLES − 1 to TRACE (VCD or FST): every cycle twice, settled before its rising
// edge at 10 ns · cycle and after it at 10 ns · cycle + 5 ns (the Amaranth simulator's clock);
// of the scopes given as $dumpvars does (LEVEL 1: the scope's own signals, 0: all below it),
// else of every scope.
//
// INPUT (little-endian): u32 magic 'TRI1', u32 width, u32 height, u32 bins, u64 max_cycles,
//   3 × width·height bytes of pixels (left, center, right), 3 × width·height bytes of idle
//   cycles before each pixel, u32 stall_length and stall_length bytes of o__ready (cyclic).
// OUTPUT: u64 cycles, u64 first_pixel_cycle, u64 last_map_cycle, u64 done_cycle, u64 result,
//   u64 fault (both sampled with done), u64 nanoseconds spent in the cycle loop,
//   width·height u64 map payloads, bins u64 histogram payloads, then for each camera
//   width·height u64 each of gradient, edges and segment payloads.
// The cycle a value is sampled is the cycle the Amaranth testbenches sample it: inputs set,
// combinational logic settled, before the rising edge.

#include <chrono>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <vector>
#include "Vtrinocular_probe.h"
#include "verilated.h"
#include "harness_io.h"
#if VM_TRACE_FST
#include "verilated_fst_c.h"
using Trace = VerilatedFstC;
#elif VM_TRACE
#include "verilated_vcd_c.h"
using Trace = VerilatedVcdC;
#endif
#if VM_TRACE    // a time in ps, when the cycle is in the window
#define DUMP(time) if (tracing && cycle >= trace_from && cycle < trace_to) trace.dump(time)
#else
#define DUMP(time)
#endif

struct Camera {
    const uint8_t *pixels, *gaps;
    size_t count, next = 0;
    unsigned idle;
    Camera(const uint8_t *p, const uint8_t *g, size_t n) : pixels(p), gaps(g), count(n), idle(g[0]) {}
    // This cycle's (valid, payload): data in bits 7:0, first in bit 8.
    bool valid() const { return next < count && idle == 0; }
    uint64_t payload() const { return next < count ? (pixels[next] | (next == 0 ? 0x100 : 0)) : 0; }
    void edge() {
        if (next >= count) return;
        if (idle) { --idle; return; }
        if (++next < count) idle = gaps[next];
    }
};

struct Tap {
    std::vector<uint64_t> values;
    void take(bool valid, uint64_t payload) { if (valid && values.size() < values.capacity()) values.push_back(payload); }
};

int main(int argc, char **argv) {
    if (argc != 3 && argc < 6) die("usage: harness INPUT OUTPUT [TRACE FROM CYCLES [LEVEL:SCOPE ...]]");
    FILE *in = std::fopen(argv[1], "rb");
    if (!in) die("cannot open input");
    if (get<uint32_t>(in) != 0x31495254) die("bad magic");
    const size_t width = get<uint32_t>(in), height = get<uint32_t>(in), bins = get<uint32_t>(in);
    const uint64_t max_cycles = get<uint64_t>(in);
    const size_t pixels = width * height;
    std::vector<uint8_t> images(3 * pixels), gaps(3 * pixels);
    if (std::fread(images.data(), 1, images.size(), in) != images.size()) die("short images");
    if (std::fread(gaps.data(), 1, gaps.size(), in) != gaps.size()) die("short gaps");
    std::vector<uint8_t> stall(get<uint32_t>(in));
    if (stall.empty() || std::fread(stall.data(), 1, stall.size(), in) != stall.size()) die("short stalls");
    std::fclose(in);

    Verilated::commandArgs(argc, argv);
#if VM_TRACE
    const bool tracing = argc >= 6;
    if (tracing) Verilated::traceEverOn(true);
#else
    if (argc >= 6) die("this build has no tracing (build it with tracing to write a waveform)");
#endif
    Vtrinocular_probe top;
#if VM_TRACE
    Trace trace;
    const uint64_t trace_from = tracing ? std::strtoull(argv[4], nullptr, 10) : 0;
    const uint64_t trace_to = tracing ? trace_from + std::strtoull(argv[5], nullptr, 10) : 0;
    if (tracing) {
        for (int k = 6; k < argc; ++k) {
            const char *colon = std::strchr(argv[k], ':');
            if (!colon) die("a trace scope is LEVEL:SCOPE");
            trace.dumpvars(std::atoi(argv[k]), colon + 1);
        }
        top.trace(&trace, 99);
        trace.open(argv[3]);
        if (!trace.isOpen()) die("cannot open the trace file");
    }
#endif
    Camera left(&images[0], &gaps[0], pixels), center(&images[pixels], &gaps[pixels], pixels),
        right(&images[2 * pixels], &gaps[2 * pixels], pixels);
    std::vector<uint64_t> map, histogram;
    map.reserve(pixels);
    histogram.reserve(bins);
    Tap taps[9];
    for (Tap &t : taps) t.values.reserve(pixels);
    uint64_t result = 0, fault = 0, cycle = 0, first_cycle = 0, last_map = 0, done_cycle = 0;
    bool done = false, started = false;

    reset(top);
    const auto loop_start = std::chrono::steady_clock::now();
    for (; cycle < max_cycles; ++cycle) {
        top.PORT(left, valid) = left.valid();     top.PORT(left, payload) = left.payload();
        top.PORT(center, valid) = center.valid(); top.PORT(center, payload) = center.payload();
        top.PORT(right, valid) = right.valid();   top.PORT(right, payload) = right.payload();
        top.PORT(o, ready) = stall[cycle % stall.size()];
        top.clk = 0;    // the falling edge has no logic: one evaluation settles both
        top.eval();
        DUMP(10000 * cycle);
        if (!started && (top.PORT(left, valid) || top.PORT(center, valid) || top.PORT(right, valid))) {
            started = true;
            first_cycle = cycle;
        }
        if (top.PORT(o, valid) && top.PORT(o, ready) && map.size() < pixels) {
            map.push_back(top.PORT(o, payload));
            last_map = cycle;
        }
        if (top.PORT(histogram, valid) && histogram.size() < bins) histogram.push_back(top.PORT(histogram, payload));
        if (top.done && !done) { done = true; result = top.result; fault = top.fault; done_cycle = cycle; }
        taps[0].take(top.PORT(left_gradient, valid), top.PORT(left_gradient, payload));
        taps[1].take(top.PORT(left_edges, valid), top.PORT(left_edges, payload));
        taps[2].take(top.PORT(left_segments, valid), top.PORT(left_segments, payload));
        taps[3].take(top.PORT(center_gradient, valid), top.PORT(center_gradient, payload));
        taps[4].take(top.PORT(center_edges, valid), top.PORT(center_edges, payload));
        taps[5].take(top.PORT(center_segments, valid), top.PORT(center_segments, payload));
        taps[6].take(top.PORT(right_gradient, valid), top.PORT(right_gradient, payload));
        taps[7].take(top.PORT(right_edges, valid), top.PORT(right_edges, payload));
        taps[8].take(top.PORT(right_segments, valid), top.PORT(right_segments, payload));
        if (done && histogram.size() == bins && map.size() == pixels) { ++cycle; break; }
        top.clk = 1;
        top.eval();
        DUMP(10000 * cycle + 5000);
        left.edge(); center.edge(); right.edge();
    }
#if VM_TRACE
    if (tracing) trace.close();
#endif
    const uint64_t loop_ns = std::chrono::duration_cast<std::chrono::nanoseconds>(
        std::chrono::steady_clock::now() - loop_start).count();
    if (!(done && histogram.size() == bins && map.size() == pixels)) {
        std::fprintf(stderr, "harness: no result within %llu cycles (%zu of %zu map pixels)\n",
                     (unsigned long long)max_cycles, map.size(), pixels);
        return 3;
    }
    for (Tap &t : taps) if (t.values.size() != pixels) die("a feature tap is incomplete");

    FILE *out = std::fopen(argv[2], "wb");
    if (!out) die("cannot open output");
    uint64_t head[7] = {cycle, first_cycle, last_map, done_cycle, result, fault, loop_ns};
    std::fwrite(head, sizeof head[0], 7, out);
    std::fwrite(map.data(), sizeof map[0], map.size(), out);
    std::fwrite(histogram.data(), sizeof histogram[0], histogram.size(), out);
    for (Tap &t : taps) std::fwrite(t.values.data(), sizeof t.values[0], t.values.size(), out);
    if (std::fclose(out) != 0) die("cannot write output");
    return 0;
}
