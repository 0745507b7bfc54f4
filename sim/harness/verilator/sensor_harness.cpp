// Verilator testbench of the whole sensor (hdl/sensor/top.py, SensorTop with the external
// frame stores), written for sim/harness/sensor_run.py.
//
// The video side runs the timing model of harness.cpp (sim/harness/pysim_backend.py): the same
// source (vertical blanking of vblank * W cycles after each frame, input gaps where
// pattern.gap(c)), the same sink (ready low where pattern.hold(c); the mask stream, when
// the top has one, sees the same ready), the same counters (cycles, pixels, first_in,
// last_in, first_out, blank_cycles, input_stall_cycles, gap_cycles).  The AXI4 master
// m_axi_* is served by ridgeflow::AxiMemory (axi_memory.h): read latency, outstanding
// bursts, optional random stalls, the 4 KB rule and the other protocol checks.  The
// AXI4-Lite port s_axi_ctrl_* is driven by a small master: before cycle 0 it can write
// the frame size (--frame-size); after the run it reads the status and counter registers
// (ridgeflow.hdl.sensor.core.REGISTERS), which are reported.
//
//   rf_sim --in FRAMES.bin --out FLOW.bin [--mask-out MASK.bin] --vblank N --p-in P
//          --p-out P --seed N --limit CYCLES --mem-bytes N [--mem-latency N]
//          [--mem-outstanding N] [--mem-stall P] [--mem-seed N] [--mem-fill BYTE]
//          [--frame-size W H] [--drain CYCLES] [--reset-cycles N] [--progress N]
//          [--vcd FILE]
//
// FRAMES.bin: as for harness.cpp (number of frames, then per frame W, H and W*H words;
// the pixel in the low 8 bits).  FLOW.bin (and MASK.bin): per output transfer two
// uint64, the data word and the flags (bit 0 = TUSER / sof, bit 1 = TLAST / eol).
// Stats: one JSON object on stdout.  Exit status: 0 done, 2 bad arguments or files,
// 3 timeout, 4 an AXI protocol error of the master (messages on stderr).
//
// Cycle c (c = 0 is the first cycle after reset and set-up):
//   1. the memory's outputs for this cycle (AxiMemory::outputs) onto m_axi_*;
//   2. source and sink as in harness.cpp;
//   3. settle (clk low), sample s_axis_video_tready, m_axis_flow_*, m_axis_mask_*, m_axi_*;
//   4. rising edge; AxiMemory::tick with the sampled master signals;
//   5. account as in harness.cpp.
// The run ends with the last flow output (`cycles`); with a mask stream it then goes on
// (`drain_cycles`, not in `cycles`) until there are as many mask transfers as flow
// transfers or --drain cycles pass without one; then the registers are read (the memory
// keeps running).  The memory's statistics cover every cycle it ran.
//
// rf_config.h (written by sim/harness/verilator_backend.py) defines RfTop, RF_SKIP_ICO (see
// harness.cpp), RF_HAS_MASK (the top has m_axis_mask_*) and RF_AXI_DATA_BYTES.

#include <chrono>
#include <cinttypes>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <ctime>
#include <memory>
#include <string>
#include <vector>

#include "verilated.h"
#if VM_TRACE
#include "verilated_vcd_c.h"
#endif

#include "rf_config.h"
#include "axi_memory.h"
#include "stall.h"

#ifndef RF_SKIP_ICO
#define RF_SKIP_ICO 0
#endif
#ifndef RF_HAS_MASK
#define RF_HAS_MASK 0
#endif
#if RF_SKIP_ICO
bool rf_skip_ico = false;
#endif

namespace {

// Register byte addresses (ridgeflow.hdl.sensor.core.REGISTERS).
struct RegName { const char* name; uint32_t addr; };
const RegName kReadBack[] = {
    {"status", 0x10}, {"frames_in", 0x14}, {"frames_flow", 0x18}, {"frames_bad", 0x1C},
    {"frames_mask", 0x20}, {"yaw", 0x24}, {"translation", 0x28},
};
const uint32_t kFrameSize = 0x0C;

struct Args {
    std::string in, out, mask_out, vcd;
    uint64_t vblank = 10, seed = 0, limit = 0, reset_cycles = 2, progress = 0;
    uint64_t mem_bytes = 0, mem_latency = 32, mem_outstanding = 8, mem_seed = 1, mem_fill = 0;
    uint64_t frame_w = 0, frame_h = 0, drain = 100000;
    double p_in = 0.0, p_out = 0.0, mem_stall = 0.0;
};

[[noreturn]] void die(const char* msg, const char* arg = "") {
    std::fprintf(stderr, "rf_sim: %s%s\n", msg, arg);
    std::exit(2);
}

uint64_t parse_u64(const char* s) {
    char* end = nullptr;
    unsigned long long v = std::strtoull(s, &end, 0);
    if (!*s || *end || *s == '-') die("not an unsigned integer: ", s);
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
        else if (opt == "--mask-out") a.mask_out = v;
        else if (opt == "--vcd") a.vcd = v;
        else if (opt == "--vblank") a.vblank = parse_u64(v);
        else if (opt == "--seed") a.seed = parse_u64(v);
        else if (opt == "--limit") { a.limit = parse_u64(v); have_limit = true; }
        else if (opt == "--reset-cycles") a.reset_cycles = parse_u64(v);
        else if (opt == "--progress") a.progress = parse_u64(v);
        else if (opt == "--p-in") a.p_in = parse_double(v);
        else if (opt == "--p-out") a.p_out = parse_double(v);
        else if (opt == "--mem-bytes") a.mem_bytes = parse_u64(v);
        else if (opt == "--mem-latency") a.mem_latency = parse_u64(v);
        else if (opt == "--mem-outstanding") a.mem_outstanding = parse_u64(v);
        else if (opt == "--mem-stall") a.mem_stall = parse_double(v);
        else if (opt == "--mem-seed") a.mem_seed = parse_u64(v);
        else if (opt == "--mem-fill") a.mem_fill = parse_u64(v);
        else if (opt == "--drain") a.drain = parse_u64(v);
        else if (opt == "--frame-size") {
            if (k + 1 >= argc) die("--frame-size needs W and H");
            a.frame_w = parse_u64(v);
            a.frame_h = parse_u64(argv[++k]);
        } else die("unknown option ", opt.c_str());
    }
    if (a.in.empty() || a.out.empty() || !have_limit || a.mem_bytes == 0)
        die("--in, --out, --limit and --mem-bytes are required");
    if (!(a.p_in >= 0.0 && a.p_in < 1.0) || !(a.p_out >= 0.0 && a.p_out < 1.0) ||
        !(a.mem_stall >= 0.0 && a.mem_stall < 1.0))
        die("stall probabilities must be in [0, 1)");
    if (a.mem_outstanding < 1 || a.mem_outstanding > 1024)
        die("--mem-outstanding must be in [1, 1024]");
    if (a.mem_latency > 1000000) die("--mem-latency must be at most 1000000");
    if (a.mem_fill > 255) die("--mem-fill must be a byte value");
    if ((a.frame_w != 0) != (a.frame_h != 0) || a.frame_w > 0xFFFF || a.frame_h > 0xFFFF)
        die("--frame-size W H: both in [1, 65535]");
#if !VM_TRACE
    if (!a.vcd.empty()) die("--vcd needs a model built with --trace");
#endif
    return a;
}

struct Frames {
    std::vector<uint8_t> words;       // pixels of all frames, in order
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
    std::vector<uint64_t> buf;
    for (uint64_t i = 0; i < nframes; ++i) {
        uint64_t wh[2];
        if (std::fread(wh, 8, 2, fp) != 2) die("truncated input file ", path.c_str());
        if (wh[0] == 0 || wh[1] == 0) die("empty frame in ", path.c_str());
        const uint64_t n = wh[0] * wh[1];
        buf.resize(n);
        if (std::fread(buf.data(), 8, n, fp) != n) die("truncated input file ", path.c_str());
        f.words.resize(total + n);
        for (uint64_t j = 0; j < n; ++j) f.words[total + j] = static_cast<uint8_t>(buf[j]);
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

void write_words(const std::string& path, const std::vector<uint64_t>& v) {
    FILE* fo = std::fopen(path.c_str(), "wb");
    if (!fo) die("cannot write ", path.c_str());
    if (!v.empty() && std::fwrite(v.data(), 8, v.size(), fo) != v.size())
        die("cannot write ", path.c_str());
    std::fclose(fo);
}

// The AXI4-Lite master's outputs for one cycle, and what it saw.
struct Lite {
    bool awvalid = false, wvalid = false, bready = false, arvalid = false, rready = false;
    uint32_t awaddr = 0, wdata = 0, araddr = 0;
};

}  // namespace

int main(int argc, char** argv) {
    Args args = parse_args(argc, argv);
    Frames fr = read_frames(args.in);
    const uint64_t n = fr.words.size();
    ridgeflow::StallPattern pattern(args.p_in, args.p_out, args.seed);

    ridgeflow::AxiMemory mem(args.mem_bytes, RF_AXI_DATA_BYTES,
                             static_cast<unsigned>(args.mem_latency),
                             static_cast<unsigned>(args.mem_outstanding));
    if (args.mem_stall > 0.0) mem.set_stall(args.mem_stall, args.mem_seed);
    else mem.set_seed(args.mem_seed);
    mem.fill(static_cast<uint8_t>(args.mem_fill));
    const unsigned nw = mem.data_words();
    ridgeflow::AxiMasterSignals msig;
    const ridgeflow::AxiSlaveSignals idle_slave{};

    auto ctx = std::make_unique<VerilatedContext>();
    ctx->commandArgs(argc, argv);
    auto top = std::make_unique<RfTop>(ctx.get(), "TOP");

    const uint64_t half = 5000;  // half a 10 ns clock period in VCD time units (1 ps)
    uint64_t t = 0;
#if VM_TRACE
    std::unique_ptr<VerilatedVcdC> tfp;
    if (!args.vcd.empty()) {
        ctx->traceEverOn(true);
        tfp = std::make_unique<VerilatedVcdC>();
        top->trace(tfp.get(), 99);
        tfp->open(args.vcd.c_str());
    }
#define RF_DUMP()              \
    do {                       \
        if (tfp) tfp->dump(t); \
    } while (0)
#else
#define RF_DUMP() do {} while (0)
#endif

    auto drive_lite = [&](const Lite& l) {
        top->s_axi_ctrl_awvalid = l.awvalid;
        top->s_axi_ctrl_awaddr = l.awaddr;
        top->s_axi_ctrl_awprot = 0;
        top->s_axi_ctrl_wvalid = l.wvalid;
        top->s_axi_ctrl_wdata = l.wdata;
        top->s_axi_ctrl_wstrb = 0xF;
        top->s_axi_ctrl_bready = l.bready;
        top->s_axi_ctrl_arvalid = l.arvalid;
        top->s_axi_ctrl_araddr = l.araddr;
        top->s_axi_ctrl_arprot = 0;
        top->s_axi_ctrl_rready = l.rready;
    };
    // The rising edge (and the memory's tick when it runs).
    auto edge = [&](bool mem_runs) {
        t += half;
        top->clk = 1;
#if RF_SKIP_ICO
        rf_skip_ico = true;  // only clk changed since the settle eval
        top->eval();
        rf_skip_ico = false;
#else
        top->eval();
#endif
        RF_DUMP();
        t += half;
        if (mem_runs) mem.tick(msig);
    };
    // One cycle outside the video run: source idle, sink ready, the given AXI4-Lite
    // outputs; the memory idle (mem_runs false: its inputs held, READY/VALID low) or
    // running.  Returns the AXI4-Lite handshakes seen.
    struct LiteSeen { bool aw, w, b, ar, r; uint32_t bresp, rdata, rresp; };
    auto side_cycle = [&](const Lite& l, bool mem_runs) {
        RIDGEFLOW_AXI_DRIVE(top, m_axi_, mem_runs ? mem.outputs() : idle_slave, nw);
        top->s_axis_video_tvalid = 0;
        top->m_axis_flow_tready = 1;
#if RF_HAS_MASK
        top->m_axis_mask_tready = 1;
#endif
        drive_lite(l);
        top->clk = 0;
        top->eval();
        RF_DUMP();
        LiteSeen s{l.awvalid && top->s_axi_ctrl_awready, l.wvalid && top->s_axi_ctrl_wready,
                   l.bready && top->s_axi_ctrl_bvalid, l.arvalid && top->s_axi_ctrl_arready,
                   l.rready && top->s_axi_ctrl_rvalid, top->s_axi_ctrl_bresp,
                   top->s_axi_ctrl_rdata, top->s_axi_ctrl_rresp};
        RIDGEFLOW_AXI_SAMPLE(msig, top, m_axi_, nw);
        edge(mem_runs);
        return s;
    };
    uint64_t side_cycles = 0;
    auto lite_write = [&](uint32_t addr, uint32_t data, bool mem_runs) {
        Lite l;
        l.awvalid = l.wvalid = l.bready = true;
        l.awaddr = addr;
        l.wdata = data;
        for (int k = 0; k < 1000; ++k) {
            const LiteSeen s = side_cycle(l, mem_runs);
            ++side_cycles;
            if (s.aw) l.awvalid = false;
            if (s.w) l.wvalid = false;
            if (s.b && !l.awvalid && !l.wvalid) return s.bresp;
        }
        die("no AXI4-Lite write response from the sensor");
    };
    auto lite_read = [&](uint32_t addr, bool mem_runs, uint32_t* resp) {
        Lite l;
        l.arvalid = l.rready = true;
        l.araddr = addr;
        for (int k = 0; k < 1000; ++k) {
            const LiteSeen s = side_cycle(l, mem_runs);
            ++side_cycles;
            if (s.ar) l.arvalid = false;
            if (s.r && !l.arvalid) { *resp = s.rresp; return s.rdata; }
        }
        die("no AXI4-Lite read response from the sensor");
    };

    // Reset: rst high for reset_cycles rising edges, everything idle.
    top->clk = 0;
    top->rst = args.reset_cycles ? 1 : 0;
    top->s_axis_video_tdata = 0;
    top->s_axis_video_tuser = 0;
    top->s_axis_video_tlast = 0;
    top->s_axis_video_tvalid = 0;
    top->m_axis_flow_tready = 0;
#if RF_HAS_MASK
    top->m_axis_mask_tready = 0;
#endif
    drive_lite(Lite{});
    RIDGEFLOW_AXI_DRIVE(top, m_axi_, idle_slave, nw);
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

    // Set-up (not counted): the frame size register, before the first pixel.
    uint64_t setup_cycles = 0;
    if (args.frame_w) {
        const uint32_t resp = lite_write(kFrameSize, static_cast<uint32_t>(
                                             args.frame_w | args.frame_h << 16), false);
        if (resp != 0) {
            std::fprintf(stderr, "rf_sim: writing frame_size answered %u\n", resp);
            return 2;
        }
        setup_cycles = side_cycles;
    }
    drive_lite(Lite{});
    top->m_axis_flow_tready = 0;

    std::vector<uint64_t> out, mask_out;
    out.reserve(2 * n);
    uint64_t n_out = 0, n_mask = 0;
    uint64_t c = 0, k = 0, blank = 0, f_idx = 0;
    int64_t first_in = -1, last_in = -1, first_out = -1, first_mask = -1;
    uint64_t stalls = 0, gaps = 0, blank_total = 0, blank_at_last = 0, hold_cycles = 0;
    std::vector<int64_t> frame_first(fr.w.size(), -1), frame_last(fr.w.size(), -1);
    std::vector<int64_t> out_frame_first;
    uint64_t next_progress = args.progress ? args.progress : UINT64_MAX;
    uint64_t cycles = 0, drain_cycles = 0;

    std::timespec cpu0{}, cpu1{};
    clock_gettime(CLOCK_PROCESS_CPUTIME_ID, &cpu0);
    auto t0 = std::chrono::steady_clock::now();
    try {
        uint64_t mask_idle = 0;
        bool flow_done = n == 0;
        while (true) {
            if (flow_done) {
#if RF_HAS_MASK
                if (n_mask >= n_out || mask_idle > args.drain) break;
#else
                break;
#endif
            }
            if (c > args.limit) {
                std::fprintf(stderr, "timeout: %" PRIu64 " of %" PRIu64 " output pixels after %"
                             PRIu64 " cycles\n", n_out, n, c);
                return 3;
            }
            RIDGEFLOW_AXI_DRIVE(top, m_axi_, mem.outputs(), nw);
            int valid = 0;
            if (blank > 0) {
                --blank;
                ++blank_total;
            } else if (k < n) {
                if (pattern.gap(c)) {
                    ++gaps;
                } else {
                    valid = 1;
                    top->s_axis_video_tdata = fr.words[k];
                    top->s_axis_video_tuser = fr.flags[k] & 1;
                    top->s_axis_video_tlast = (fr.flags[k] >> 1) & 1;
                }
            }
            top->s_axis_video_tvalid = valid;
            const int ready = pattern.hold(c) ? 0 : 1;
            top->m_axis_flow_tready = ready;
#if RF_HAS_MASK
            top->m_axis_mask_tready = ready;
#endif
            top->clk = 0;
            top->eval();
            RF_DUMP();
            const int i_ready = top->s_axis_video_tready;
            const int o_valid = top->m_axis_flow_tvalid;
            const uint64_t o_data = static_cast<uint64_t>(top->m_axis_flow_tdata);
            const uint64_t o_flags = static_cast<uint64_t>(top->m_axis_flow_tuser) |
                                     (static_cast<uint64_t>(top->m_axis_flow_tlast) << 1);
#if RF_HAS_MASK
            const int m_valid = top->m_axis_mask_tvalid;
            const uint64_t m_data = static_cast<uint64_t>(top->m_axis_mask_tdata);
            const uint64_t m_flags = static_cast<uint64_t>(top->m_axis_mask_tuser) |
                                     (static_cast<uint64_t>(top->m_axis_mask_tlast) << 1);
#endif
            RIDGEFLOW_AXI_SAMPLE(msig, top, m_axi_, nw);
            edge(true);
            if (valid && i_ready) {
                if (first_in < 0) first_in = static_cast<int64_t>(c);
                last_in = static_cast<int64_t>(c);
                if (frame_first[f_idx] < 0) frame_first[f_idx] = static_cast<int64_t>(c);
                frame_last[f_idx] = static_cast<int64_t>(c);
                blank_at_last = blank_total;
                ++k;
                if (k == fr.frame_end[f_idx]) {
                    blank = args.vblank * fr.w[f_idx];
                    ++f_idx;
                }
            } else if (valid) {
                ++stalls;
            }
            if (!flow_done && o_valid && ready) {
                if (first_out < 0) first_out = static_cast<int64_t>(c);
                if (o_flags & 1) out_frame_first.push_back(static_cast<int64_t>(c));
                out.push_back(o_data);
                out.push_back(o_flags);
                ++n_out;
                if (n_out >= next_progress) {
                    std::fprintf(stderr, "progress %" PRIu64 " %" PRIu64 "\n", n_out, n);
                    std::fflush(stderr);
                    next_progress += args.progress;
                }
                if (n_out == n) {
                    flow_done = true;
                    cycles = c + 1;
                }
            } else if (!flow_done && o_valid) {
                ++hold_cycles;
            }
#if RF_HAS_MASK
            ++mask_idle;
            if (m_valid && ready) {
                if (first_mask < 0) first_mask = static_cast<int64_t>(c);
                mask_out.push_back(m_data);
                mask_out.push_back(m_flags);
                ++n_mask;
                mask_idle = 0;
            }
#endif
            if (flow_done && c + 1 > cycles) ++drain_cycles;
            ++c;
        }
    } catch (const ridgeflow::AxiProtocolError& e) {
        std::fprintf(stderr, "axi: %s\n", e.what());
        return 4;
    }
    auto t1 = std::chrono::steady_clock::now();
    clock_gettime(CLOCK_PROCESS_CPUTIME_ID, &cpu1);

    // Read the registers back (the memory keeps running: write-backs may still finish).
    std::string regs;
    try {
        for (const auto& r : kReadBack) {
            uint32_t resp = 0;
            const uint32_t v = lite_read(r.addr, true, &resp);
            char buf[96];
            std::snprintf(buf, sizeof buf, "%s\"%s\": %s", regs.empty() ? "" : ", ", r.name,
                          resp == 0 ? std::to_string(v).c_str() : "null");
            regs += buf;
        }
    } catch (const ridgeflow::AxiProtocolError& e) {
        std::fprintf(stderr, "axi: %s\n", e.what());
        return 4;
    }
    top->clk = 0;
    top->eval();
    RF_DUMP();
#if VM_TRACE
    if (tfp) tfp->close();
#endif
    top->final();

    write_words(args.out, out);
    if (!args.mask_out.empty()) write_words(args.mask_out, mask_out);

    const double secs = std::chrono::duration<double>(t1 - t0).count();
    const double cpu = (cpu1.tv_sec - cpu0.tv_sec) + 1e-9 * (cpu1.tv_nsec - cpu0.tv_nsec);
    auto opt = [](int64_t v) { return v < 0 ? std::string("null") : std::to_string(v); };
    auto list = [&](const std::vector<int64_t>& v) {
        std::string s = "[";
        for (size_t i = 0; i < v.size(); ++i) s += (i ? ", " : "") + opt(v[i]);
        return s + "]";
    };
    const auto& ms = mem.stats();
    std::printf("{\"cycles\": %" PRIu64 ", \"pixels\": %" PRIu64 ", \"first_in\": %s, "
                "\"last_in\": %s, \"first_out\": %s, \"blank_cycles\": %" PRIu64
                ", \"input_stall_cycles\": %" PRIu64 ", \"gap_cycles\": %" PRIu64
                ", \"outputs\": %" PRIu64 ", \"output_hold_cycles\": %" PRIu64
                ", \"reset_cycles\": %" PRIu64 ", \"setup_cycles\": %" PRIu64
                ", \"drain_cycles\": %" PRIu64 ", \"has_mask\": %d, \"mask_outputs\": %" PRIu64
                ", \"first_mask\": %s, \"frame_first_in\": %s, \"frame_last_in\": %s"
                ", \"out_frame_first\": %s, \"registers\": {%s}"
                ", \"mem\": {\"cycles\": %" PRIu64 ", \"ar\": %" PRIu64 ", \"aw\": %" PRIu64
                ", \"r_beats\": %" PRIu64 ", \"w_beats\": %" PRIu64 ", \"max_reads\": %" PRIu64
                ", \"max_writes\": %" PRIu64 "}"
                ", \"sim_seconds\": %.9g, \"sim_cpu_seconds\": %.9g, \"sim_cycles_per_s\": %.6g"
                ", \"skip_ico\": %d}\n",
                cycles, k, opt(first_in).c_str(), opt(last_in).c_str(), opt(first_out).c_str(),
                blank_at_last, stalls, gaps, n_out, hold_cycles, args.reset_cycles,
                setup_cycles, drain_cycles, RF_HAS_MASK, n_mask, opt(first_mask).c_str(),
                list(frame_first).c_str(), list(frame_last).c_str(),
                list(out_frame_first).c_str(), regs.c_str(),
                ms.cycles, ms.ar, ms.aw, ms.r_beats, ms.w_beats, ms.max_reads, ms.max_writes,
                secs, cpu, secs > 0 ? c / secs : 0.0, RF_SKIP_ICO);
    return 0;
}
