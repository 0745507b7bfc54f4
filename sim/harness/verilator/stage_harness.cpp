// Generic Verilator testbench for a stage top exported by sim/toolchain/export.py.
//
// Runs the cycle model of sim/harness/pysim_backend.py exactly (same decisions in the
// same order each cycle, same cycle 0, same counters: cycles, pixels,
// first_in, last_in, first_out, blank_cycles, input_stall_cycles,
// gap_cycles), so that for one seed both backends see the same traces and
// produce the same outputs and stats.  VCD times are in ps, one cycle 10 ns
// (inputs change at the falling edge, 5 ns before the rising one).
//
//   rf_sim --in FRAMES.bin --out OUTPUT.bin --vblank N --p-in P --p-out P
//          --seed N --limit CYCLES [--reset-cycles N] [--progress N] [--vcd FILE]
//
// FRAMES.bin (little-endian uint64): number of frames, then per frame W, H and
// W*H data words (row-major; already masked to the width of s_axis_tdata).
// OUTPUT.bin: per output transfer two uint64: the data word (m_axis_tdata) and
// the flags (bit 0 = TUSER / sof, bit 1 = TLAST / eol).  Stats: one JSON
// object on stdout.  --vcd needs a model built with --trace (VM_TRACE).
// Exit status: 0 done, 2 bad arguments or files, 3 timeout (message on stderr).
//
// The model: rf_config.h (written next to the Verilated model by
// sim/harness/verilator_backend.py) includes the model's header and defines
//   RfTop          the Verilated class,
//   RF_HAS_SIZE    1 when the top has frame_width / frame_height,
//   RF_HAS_ERROR   1 when the top has error,
//   RF_SKIP_ICO    1 when the model's input-combinational region can be told to
//                  skip (sim/harness/verilator_backend.py patches the generated
//                  trigger, see there): the rising-edge eval() changes only
//                  clk, so re-running the logic fed by the other inputs there
//                  is redundant; skipping it is about a third of the work.
//
// Cycle c (c = 0 is the first cycle after reset is released):
//   1. source: during vertical blanking count it down; else if a pixel waits,
//      a gap when pattern.gap(c), else present it (valid = 1);
//   2. sink: ready = !pattern.hold(c);
//   3. settle (clk low), sample s_axis_tready, m_axis_tvalid, m_axis_t*;
//   4. rising edge;
//   5. account: an input transfer (valid & ready) advances the source; after a
//      frame's last pixel, blanking of vblank * W cycles starts and the next
//      frame's size is applied to frame_width / frame_height; an output
//      transfer (m_axis_tvalid & ready) is recorded.
// Before cycle 0, rst is held high for --reset-cycles cycles (valid = ready =
// 0, the first frame's size applied); registers then hold their initial
// values, as at the start of Amaranth's simulator.

#include <chrono>
#include <cinttypes>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <memory>
#include <string>
#include <vector>

#include "verilated.h"
#if VM_TRACE
#include "verilated_vcd_c.h"
#endif

#include "rf_config.h"
#include "stall.h"

#include <ctime>

#ifndef RF_SKIP_ICO
#define RF_SKIP_ICO 0
#endif
#if RF_SKIP_ICO
// Read by the patched ___eval_triggers__ico of the model.
bool rf_skip_ico = false;
#endif

namespace {

struct Args {
    std::string in, out, vcd;
    uint64_t vblank = 10, seed = 0, limit = 0, reset_cycles = 2, progress = 0;
    double p_in = 0.0, p_out = 0.0;
};

[[noreturn]] void die(const char* msg, const char* arg = "") {
    std::fprintf(stderr, "rf_sim: %s%s\n", msg, arg);
    std::exit(2);
}

uint64_t parse_u64(const char* s) {
    char* end = nullptr;
    unsigned long long v = std::strtoull(s, &end, 0);
    if (!*s || *end) die("not an unsigned integer: ", s);
    return v;
}

double parse_double(const char* s) {
    char* end = nullptr;
    double v = std::strtod(s, &end);  // accepts Python's float.hex() exactly
    if (!*s || *end) die("not a number: ", s);
    return v;
}

Args parse_args(int argc, char** argv) {
    Args a;
    bool have_limit = false;
    for (int k = 1; k < argc; ++k) {
        std::string opt = argv[k];
        if (opt.rfind("+verilator", 0) == 0) continue;
        if (k + 1 >= argc) die("missing value for ", argv[k]);
        const char* v = argv[++k];
        if (opt == "--in") a.in = v;
        else if (opt == "--out") a.out = v;
        else if (opt == "--vcd") a.vcd = v;
        else if (opt == "--vblank") a.vblank = parse_u64(v);
        else if (opt == "--seed") a.seed = parse_u64(v);
        else if (opt == "--limit") { a.limit = parse_u64(v); have_limit = true; }
        else if (opt == "--reset-cycles") a.reset_cycles = parse_u64(v);
        else if (opt == "--progress") a.progress = parse_u64(v);
        else if (opt == "--p-in") a.p_in = parse_double(v);
        else if (opt == "--p-out") a.p_out = parse_double(v);
        else die("unknown option ", opt.c_str());
    }
    if (a.in.empty() || a.out.empty() || !have_limit) die("--in, --out and --limit are required");
    if (!(a.p_in >= 0.0 && a.p_in < 1.0) || !(a.p_out >= 0.0 && a.p_out < 1.0))
        die("stall probabilities must be in [0, 1)");
#if !VM_TRACE
    if (!a.vcd.empty()) die("--vcd needs a model built with --trace");
#endif
    return a;
}

struct Frames {
    std::vector<uint64_t> words;      // data words of all frames, in order
    std::vector<uint8_t> flags;       // bit 0 sof, bit 1 eol
    std::vector<uint64_t> frame_end;  // cumulative pixel counts
    std::vector<uint64_t> w, h;
};

Frames read_frames(const std::string& path) {
    Frames f;
    FILE* fp = std::fopen(path.c_str(), "rb");
    if (!fp) die("cannot open ", path.c_str());
    uint64_t nframes = 0;
    if (std::fread(&nframes, 8, 1, fp) != 1) die("truncated input file ", path.c_str());
    uint64_t total = 0;
    for (uint64_t i = 0; i < nframes; ++i) {
        uint64_t wh[2];
        if (std::fread(wh, 8, 2, fp) != 2) die("truncated input file ", path.c_str());
        uint64_t n = wh[0] * wh[1];
        if (wh[0] == 0 || wh[1] == 0) die("empty frame in ", path.c_str());
        f.words.resize(total + n);
        if (std::fread(f.words.data() + total, 8, n, fp) != n)
            die("truncated input file ", path.c_str());
        f.flags.resize(total + n, 0);
        f.flags[total] |= 1;
        for (uint64_t y = 0; y < wh[1]; ++y) f.flags[total + y * wh[0] + wh[0] - 1] |= 2;
        total += n;
        f.frame_end.push_back(total);
        f.w.push_back(wh[0]);
        f.h.push_back(wh[1]);
    }
    std::fclose(fp);
    return f;
}

}  // namespace

int main(int argc, char** argv) {
    Args args = parse_args(argc, argv);
    Frames fr = read_frames(args.in);
    const uint64_t n = fr.words.size();
    ridgeflow::StallPattern pattern(args.p_in, args.p_out, args.seed);

    auto ctx = std::make_unique<VerilatedContext>();
    ctx->commandArgs(argc, argv);
    auto top = std::make_unique<RfTop>(ctx.get(), "TOP");

    // Half a 10 ns clock period in VCD time units (1 ps).
    const uint64_t half = 5000;
    uint64_t t = 0;
#if VM_TRACE
    std::unique_ptr<VerilatedVcdC> tfp;
    if (!args.vcd.empty()) {
        ctx->traceEverOn(true);
        tfp = std::make_unique<VerilatedVcdC>();
        top->trace(tfp.get(), 99);
        tfp->open(args.vcd.c_str());
    }
#define RF_DUMP()          \
    do {                   \
        if (tfp) tfp->dump(t); \
    } while (0)
#else
#define RF_DUMP() do {} while (0)
#endif

    // Reset: rst high for reset_cycles rising edges, source and sink idle.
    top->clk = 0;
    top->rst = args.reset_cycles ? 1 : 0;
    top->s_axis_tvalid = 0;
    top->s_axis_tdata = 0;
    top->s_axis_tuser = 0;
    top->s_axis_tlast = 0;
    top->m_axis_tready = 0;
#if RF_HAS_SIZE
    if (!fr.w.empty()) {
        top->frame_width = fr.w[0];
        top->frame_height = fr.h[0];
    }
#endif
    top->eval();
    for (uint64_t r = 0; r < args.reset_cycles; ++r) {
        RF_DUMP();
        t += half;
        top->clk = 1;
        top->eval();
        RF_DUMP();
        t += half;
        top->clk = 0;
        top->eval();
    }
    top->rst = 0;

    std::vector<uint64_t> out;
    out.reserve(2 * n);
    uint64_t n_out = 0;
    uint64_t c = 0, k = 0, blank = 0, f_idx = 0;
    int64_t first_in = -1, last_in = -1, first_out = -1;
    uint64_t stalls = 0, gaps = 0, blank_total = 0, blank_at_last = 0;
#if RF_HAS_ERROR
    uint64_t error_cycles = 0;
#endif
    uint64_t next_progress = args.progress ? args.progress : UINT64_MAX;

    std::timespec cpu0{}, cpu1{};
    clock_gettime(CLOCK_PROCESS_CPUTIME_ID, &cpu0);
    auto t0 = std::chrono::steady_clock::now();
    while (n_out < n) {
        if (c > args.limit) {
            std::fprintf(stderr, "timeout: %" PRIu64 " of %" PRIu64 " output pixels after %" PRIu64
                         " cycles\n", n_out, n, c);
            return 3;
        }
        int valid = 0;
        if (blank > 0) {
            --blank;
            ++blank_total;
        } else if (k < n) {
            if (pattern.gap(c)) {
                ++gaps;
            } else {
                valid = 1;
                top->s_axis_tdata = fr.words[k];
                top->s_axis_tuser = fr.flags[k] & 1;
                top->s_axis_tlast = (fr.flags[k] >> 1) & 1;
            }
        }
        top->s_axis_tvalid = valid;
        const int ready = pattern.hold(c) ? 0 : 1;
        top->m_axis_tready = ready;
        top->clk = 0;
        top->eval();
        RF_DUMP();
        const int i_ready = top->s_axis_tready;
        const int o_valid = top->m_axis_tvalid;
        const uint64_t o_data = static_cast<uint64_t>(top->m_axis_tdata);
        const uint64_t o_flags = static_cast<uint64_t>(top->m_axis_tuser) |
                                 (static_cast<uint64_t>(top->m_axis_tlast) << 1);
#if RF_HAS_ERROR
        error_cycles += top->error ? 1 : 0;
#endif
        t += half;
        top->clk = 1;
#if RF_SKIP_ICO
        rf_skip_ico = true;  // only clk changed since the settle eval above
        top->eval();
        rf_skip_ico = false;
#else
        top->eval();
#endif
        RF_DUMP();
        t += half;
        if (valid && i_ready) {
            if (first_in < 0) first_in = static_cast<int64_t>(c);
            last_in = static_cast<int64_t>(c);
            blank_at_last = blank_total;
            ++k;
            if (k == fr.frame_end[f_idx]) {
                blank = args.vblank * fr.w[f_idx];
                ++f_idx;
#if RF_HAS_SIZE
                if (f_idx < fr.w.size()) {
                    top->frame_width = fr.w[f_idx];
                    top->frame_height = fr.h[f_idx];
                }
#endif
            }
        } else if (valid) {
            ++stalls;
        }
        if (o_valid && ready) {
            if (first_out < 0) first_out = static_cast<int64_t>(c);
            out.push_back(o_data);
            out.push_back(o_flags);
            ++n_out;
            if (n_out >= next_progress) {
                std::fprintf(stderr, "progress %" PRIu64 " %" PRIu64 "\n", n_out, n);
                std::fflush(stderr);
                next_progress += args.progress;
            }
        }
        ++c;
    }
    auto t1 = std::chrono::steady_clock::now();
    clock_gettime(CLOCK_PROCESS_CPUTIME_ID, &cpu1);
    top->clk = 0;
    top->eval();
    RF_DUMP();
#if VM_TRACE
    if (tfp) tfp->close();
#endif
    top->final();

    FILE* fo = std::fopen(args.out.c_str(), "wb");
    if (!fo) die("cannot write ", args.out.c_str());
    if (!out.empty() && std::fwrite(out.data(), 8, out.size(), fo) != out.size())
        die("cannot write ", args.out.c_str());
    std::fclose(fo);

    const double secs = std::chrono::duration<double>(t1 - t0).count();
    const double cpu = (cpu1.tv_sec - cpu0.tv_sec) + 1e-9 * (cpu1.tv_nsec - cpu0.tv_nsec);
    auto opt = [](int64_t v) { return v < 0 ? std::string("null") : std::to_string(v); };
    std::printf("{\"cycles\": %" PRIu64 ", \"pixels\": %" PRIu64 ", \"first_in\": %s, "
                "\"last_in\": %s, \"first_out\": %s, \"blank_cycles\": %" PRIu64 ", \"input_stall_cycles\": %" PRIu64
                ", \"gap_cycles\": %" PRIu64 ", \"outputs\": %" PRIu64 ", \"reset_cycles\": %" PRIu64
                ", \"sim_seconds\": %.9g, \"sim_cpu_seconds\": %.9g, \"sim_cycles_per_s\": %.6g"
                ", \"skip_ico\": %d",
                c, k, opt(first_in).c_str(), opt(last_in).c_str(), opt(first_out).c_str(), blank_at_last, stalls, gaps,
                n_out, args.reset_cycles, secs, cpu, secs > 0 ? c / secs : 0.0, RF_SKIP_ICO);
#if RF_HAS_ERROR
    std::printf(", \"error_cycles\": %" PRIu64, error_cycles);
#endif
    std::printf("}\n");
    return 0;
}
