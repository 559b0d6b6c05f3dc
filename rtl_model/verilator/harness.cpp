// The Verilator scoreboard of the RTL units: the same checks as the cocotb one
// (pyharness/rtl_tb.py), compiled, for large vector sets.
//
// pyharness/rtl_verilator.py generates ports.inc (the unit's class, its input, output and
// configuration ports, and how each is put and taken as 32-bit words) and a stimulus file; this
// harness resets the unit, makes the configuration writes a clock each, then drives the input
// stream with in_valid after random gaps (held until in_ready) and lowers out_ready at random,
// and compares each accepted output, in order, with the next expected one. Any latency works.
//
//   Vtb STIMULUS GAP READY SEED [WAVES.fst]
//
// Prints one line: "PASS cycles latency interval", "MISMATCH record field expected actual"
// (hex, the first mismatch) or "TIMEOUT outputs" (no output for 100000 clocks).
#include <cinttypes>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <string>
#include <vector>

#include "verilated.h"
#if VM_TRACE
#include "verilated_fst_c.h"
#endif

typedef std::vector<uint32_t> Words;

// a port of any width, from and to little-endian 32-bit words (Verilator keeps ports of up to 8,
// 16, 32 and 64 bits in integers, wider ones in VlWide arrays)
static void put(CData &p, const Words &w) { p = (CData)w[0]; }
static void put(SData &p, const Words &w) { p = (SData)w[0]; }
static void put(IData &p, const Words &w) { p = w[0]; }
static void put(QData &p, const Words &w) { p = (QData)w[0] | ((QData)w[1] << 32); }
template <std::size_t N> static void put(VlWide<N> &p, const Words &w)
{
    for (std::size_t k = 0; k < N; k++) p[k] = k < w.size() ? w[k] : 0;
}
static void take(const CData &p, Words &w) { w.assign(1, p); }
static void take(const SData &p, Words &w) { w.assign(1, p); }
static void take(const IData &p, Words &w) { w.assign(1, p); }
static void take(const QData &p, Words &w) { w = {(uint32_t)p, (uint32_t)(p >> 32)}; }
template <std::size_t N> static void take(const VlWide<N> &p, Words &w)
{
    w.assign(N, 0);
    for (std::size_t k = 0; k < N; k++) w[k] = p[k];
}

#include "ports.inc"

static Words parse_hex(const char *s)
{
    std::string h(s);
    Words w((h.size() + 7) / 8 + 2, 0);
    int bit = 0;
    for (int i = (int)h.size() - 1; i >= 0; i--, bit += 4) {
        char c = h[i];
        uint32_t v = c <= '9' ? c - '0' : (c | 0x20) - 'a' + 10;
        w[bit / 32] |= v << (bit % 32);
    }
    return w;
}

static std::string hex_of(const Words &w, int bits)
{
    std::string s;
    int n = bits > 0 ? (bits + 3) / 4 : (int)w.size() * 8;
    for (int i = n - 1; i >= 0; i--) {
        uint32_t v = (size_t)(i / 8) < w.size() ? (w[i / 8] >> ((i % 8) * 4)) & 15 : 0;
        if (s.empty() && v == 0 && i > 0) continue;
        s += "0123456789abcdef"[v];
    }
    return "0x" + s;
}

static bool equal_bits(const Words &a, const Words &b, int bits)
{
    size_t n = a.size() > b.size() ? a.size() : b.size();
    for (size_t k = 0; k < n; k++) {
        uint32_t x = k < a.size() ? a[k] : 0, y = k < b.size() ? b[k] : 0;
        if (bits > 0) {
            int lo = (int)k * 32;
            if (lo >= bits) break;
            if (bits - lo < 32) {
                uint32_t m = (1u << (bits - lo)) - 1;
                x &= m;
                y &= m;
            }
        }
        if (x != y) return false;
    }
    return true;
}

// xorshift64*: the harness's own random stream, the same for a seed on every machine
static uint64_t rng_state;
static double uniform()
{
    rng_state ^= rng_state >> 12;
    rng_state ^= rng_state << 25;
    rng_state ^= rng_state >> 27;
    return (double)((rng_state * 2685821657736338717ULL) >> 11) / 9007199254740992.0;
}

struct Expect {
    long rec;
    std::vector<int> present;
    std::vector<Words> value;
    std::vector<int> mask;
};

int main(int argc, char **argv)
{
    if (argc < 5) {
        fprintf(stderr, "usage: %s STIMULUS GAP READY SEED [WAVES.fst]\n", argv[0]);
        return 2;
    }
    FILE *f = fopen(argv[1], "r");
    if (!f) {
        fprintf(stderr, "%s: cannot open\n", argv[1]);
        return 2;
    }
    const double gap = atof(argv[2]), ready = atof(argv[3]);
    rng_state = strtoull(argv[4], nullptr, 10) * 0x9E3779B97F4A7C15ULL + 1;
    char tok[65536];
    long n;
    // config: per write, its port count, then port index and value pairs
    std::vector<std::vector<std::pair<int, Words>>> config;
    if (fscanf(f, "%65535s %ld", tok, &n) != 2) return 2;
    config.resize(n);
    for (long k = 0; k < n; k++) {
        int m;
        if (fscanf(f, "%d", &m) != 1) return 2;
        for (int j = 0; j < m; j++) {
            int port;
            if (fscanf(f, "%d %65535s", &port, tok) != 2) return 2;
            config[k].push_back({port, parse_hex(tok)});
        }
    }
    std::vector<std::vector<Words>> inputs;
    if (fscanf(f, "%65535s %ld", tok, &n) != 2) return 2;
    inputs.resize(n);
    for (long k = 0; k < n; k++)
        for (int j = 0; j < N_IN; j++) {
            if (fscanf(f, "%65535s", tok) != 1) return 2;
            inputs[k].push_back(parse_hex(tok));
        }
    std::vector<Expect> outs;
    if (fscanf(f, "%65535s %ld", tok, &n) != 2) return 2;
    outs.resize(n);
    for (long k = 0; k < n; k++) {
        Expect &e = outs[k];
        if (fscanf(f, "%ld", &e.rec) != 1) return 2;
        for (int j = 0; j < N_OUT; j++) {
            int mask;
            if (fscanf(f, "%65535s %d", tok, &mask) != 2) return 2;
            e.present.push_back(tok[0] != '-');
            e.value.push_back(tok[0] != '-' ? parse_hex(tok) : Words{0});
            e.mask.push_back(mask);
        }
    }
    fclose(f);

    VerilatedContext ctx;
    TOP *top = new TOP(&ctx);
#if VM_TRACE
    VerilatedFstC *tr = nullptr;
    if (argc > 5) {
        ctx.traceEverOn(true);
        tr = new VerilatedFstC;
        top->trace(tr, 99);
        tr->open(argv[5]);
    }
#endif
    uint64_t t = 0;
    auto tick = [&]() {
        top->clk = 1;
        top->eval();
#if VM_TRACE
        if (tr) tr->dump(t);
#endif
        t++;
        top->clk = 0;
        top->eval();
#if VM_TRACE
        if (tr) tr->dump(t);
#endif
        t++;
    };
    top->clk = 0;
    top->rst = 1;
    top->in_valid = 0;
    top->out_ready = 0;
    top->eval();
    for (int k = 0; k < 3; k++) tick();
    top->rst = 0;
    for (auto &w : config) {
        for (auto &pv : w) set_config(top, pv.first, pv.second);
        top->eval();
        tick();
    }
    clear_config(top);
    top->eval();
    tick();

    size_t k_in = 0, k_out = 0;
    long cycles = 0, idle = 0, first_in = -1, first_out = -1, last_out = -1;
    bool holding = false;
    Words got;
    while (k_out < outs.size()) {
        if (k_in < inputs.size() && (holding || uniform() >= gap)) {
            set_inputs(top, inputs[k_in]);
            top->in_valid = 1;
            holding = true;
        } else {
            top->in_valid = 0;
        }
        top->out_ready = uniform() < ready ? 1 : 0;
        top->eval();
        cycles++;
        if (holding && top->in_ready) {
            k_in++;
            holding = false;
            if (first_in < 0) first_in = cycles;
        }
        if (top->out_valid && top->out_ready) {
            idle = 0;
            const Expect &e = outs[k_out];
            for (int j = 0; j < N_OUT; j++) {
                if (!e.present[j]) continue;
                get_output(top, j, got);
                if (!equal_bits(got, e.value[j], e.mask[j])) {
                    printf("MISMATCH %ld %s %s %s %d\n", e.rec, OUT_NAMES[j], hex_of(e.value[j], e.mask[j]).c_str(),
                           hex_of(got, e.mask[j]).c_str(), e.mask[j]);
                    return 1;
                }
            }
            k_out++;
            if (first_out < 0) first_out = cycles;
            last_out = cycles;
        } else if (++idle > 100000) {
            printf("TIMEOUT %zu\n", k_out);
            return 1;
        }
        tick();
    }
    const double ii = outs.size() > 1 ? (double)(last_out - first_out) / (double)(outs.size() - 1) : 0.0;
    printf("PASS %ld %ld %.6f\n", cycles, first_out >= 0 && first_in >= 0 ? first_out - first_in : 0L, ii);
#if VM_TRACE
    if (tr) tr->close();
#endif
    top->final();
    delete top;
    return 0;
}
