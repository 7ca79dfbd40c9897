// What both Verilator harnesses share: the port-name spelling, errors, reading the input file.
#pragma once

#include <cstdint>
#include <cstdio>
#include <cstdlib>

// Verilator spells the `__` of Amaranth's port names (`left__valid`) as `___05F`.
#define PORT(stream, member) stream##___05F##member

static void die(const char *what) { std::fprintf(stderr, "harness: %s\n", what); std::exit(1); }

template <typename T> static T get(FILE *f) {
    T value;
    if (std::fread(&value, sizeof value, 1, f) != 1) die("input file too short");
    return value;
}

// One reset cycle before the first: the reset high through a rising edge, the clock left low.
template <typename Top> static void reset(Top &top) {
    top.clk = 0;
    top.rst = 1;
    top.eval();
    top.clk = 1; top.eval(); top.clk = 0; top.eval();
    top.rst = 0;
}
