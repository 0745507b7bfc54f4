// Verilator testbench of the whole sensor (hdl/sensor/top.py, SensorTop with the external
// frame stores), written for sim/harness/sensor_run.py.
//
// The video side is harness_core.h's, as for every stage (stage_harness.cpp): the same
// source (vertical blanking of vblank * W cycles after each frame, input gaps where
// pattern.gap(c)) into s_axis_video_*, the same sink (ready low where pattern.hold(c);
// the mask stream, when the top has one, sees the same ready) on m_axis_flow_*, the same
// counters.  The AXI4 master m_axi_* is served by ridgeflow::AxiMemory (axi_memory.h):
// read latency, outstanding bursts, optional random stalls, the 4 KB rule and the other
// protocol checks.  The AXI4-Lite port s_axi_ctrl_* is driven by a small master: before
// cycle 0 it can write the frame size (--frame-size); after the run it reads the status,
// counter and range-guard registers (ridgeflow.hdl.sensor.core.REGISTERS), which are
// reported.
//
//   rf_sim --in FRAMES.bin --out FLOW.bin [--mask-out MASK.bin] --vblank N --p-in P
//          --p-out P --seed N --limit CYCLES --mem-bytes N [--mem-latency N]
//          [--mem-outstanding N] [--mem-stall P] [--mem-seed N] [--mem-fill BYTE]
//          [--frame-size W H] [--drain CYCLES] [--reset-cycles N] [--progress N]
//          [--vcd FILE]
//
// FRAMES.bin: the pixel in the low 8 bits of each word.  FLOW.bin (and MASK.bin): the
// transfers of m_axis_flow_* (m_axis_mask_*).  Stats: one JSON object on stdout
// (harness_core.h's keys; setup_cycles, drain_cycles, has_mask, mask_outputs,
// first_mask, frame_first_in, frame_last_in, out_frame_first, registers, mem).  Exit
// status: 0 done, 2 bad arguments or files, 3 timeout, 4 an AXI protocol error of the
// master (messages on stderr).
//
// Cycle c (c = 0 is the first cycle after reset and set-up), harness_core.h's with the
// memory:
//   1. the memory's outputs for this cycle (AxiMemory::outputs) onto m_axi_*;
//   2. source and sink;
//   3. settle, sample s_axis_video_tready, m_axis_flow_*, m_axis_mask_*, m_axi_*;
//   4. rising edge; AxiMemory::tick with the sampled master signals;
//   5. account.
// The run ends with the last flow output (`cycles`); with a mask stream it then goes on
// (`drain_cycles`, not in `cycles`) until there are as many mask transfers as flow
// transfers or --drain cycles pass without one; then the registers are read (the memory
// keeps running).  The memory's statistics cover every cycle it ran.
//
// rf_config.h (written by sim/harness/verilator_backend.py) defines RfTop, RF_SKIP_ICO (see
// harness_core.h), RF_HAS_MASK (the top has m_axis_mask_*) and RF_AXI_DATA_BYTES.

#include <cstdint>
#include <cstdio>
#include <string>
#include <vector>

#include "rf_config.h"
#include "harness_core.h"
#include "axi_memory.h"

#ifndef RF_HAS_MASK
#define RF_HAS_MASK 0
#endif

using namespace ridgeflow;

namespace {

enum : int { kExitAxiError = 4 };

// Register byte addresses (ridgeflow.hdl.sensor.core.REGISTERS).
struct RegName { const char* name; uint32_t addr; };
const RegName kReadBack[] = {
    {"status", 0x10}, {"frames_in", 0x14}, {"frames_flow", 0x18}, {"frames_bad", 0x1C},
    {"frames_mask", 0x20}, {"yaw", 0x24}, {"translation", 0x28}, {"flow_clamped", 0x2C},
};
const uint32_t kFrameSize = 0x0C;

// The options besides harness_core.h's.
struct MemArgs {
    std::string mask_out;
    uint64_t mem_bytes = 0, mem_latency = 32, mem_outstanding = 8, mem_seed = 1, mem_fill = 0;
    uint64_t frame_w = 0, frame_h = 0, drain = 100000;
    double mem_stall = 0.0;
};

VideoArgs parse_args(int argc, char** argv, MemArgs& m) {
    const VideoArgs a = parse_video_args(argc, argv, [&](const std::string& opt, const char* v,
                                                         char** av, int& k) {
        if (opt == "--mask-out") m.mask_out = v;
        else if (opt == "--mem-bytes") m.mem_bytes = parse_u64(v);
        else if (opt == "--mem-latency") m.mem_latency = parse_u64(v);
        else if (opt == "--mem-outstanding") m.mem_outstanding = parse_u64(v);
        else if (opt == "--mem-stall") m.mem_stall = parse_double(v);
        else if (opt == "--mem-seed") m.mem_seed = parse_u64(v);
        else if (opt == "--mem-fill") m.mem_fill = parse_u64(v);
        else if (opt == "--drain") m.drain = parse_u64(v);
        else if (opt == "--frame-size") {
            if (k + 1 >= argc) die("--frame-size needs W and H");
            m.frame_w = parse_u64(v);
            m.frame_h = parse_u64(av[++k]);
        } else return false;
        return true;
    });
    if (m.mem_bytes == 0) die("--mem-bytes is required");
    if (!is_probability(m.mem_stall)) die("stall probabilities must be in [0, 1)");
    if (m.mem_outstanding < 1 || m.mem_outstanding > 1024)
        die("--mem-outstanding must be in [1, 1024]");
    if (m.mem_latency > 1000000) die("--mem-latency must be at most 1000000");
    if (m.mem_fill > 255) die("--mem-fill must be a byte value");
    if ((m.frame_w != 0) != (m.frame_h != 0) || m.frame_w > 0xFFFF || m.frame_h > 0xFFFF)
        die("--frame-size W H: both in [1, 65535]");
    return a;
}

// The AXI4-Lite master's outputs for one cycle, and the handshakes it saw.
struct Lite {
    bool awvalid = false, wvalid = false, bready = false, arvalid = false, rready = false;
    uint32_t awaddr = 0, wdata = 0, araddr = 0;
};
struct LiteSeen { bool aw, w, b, ar, r; uint32_t bresp, rdata, rresp; };

// The sensor with its memory and its AXI4-Lite master, outside the video run.
class SideBus {
public:
    SideBus(ModelClock<RfTop>& top, AxiMemory& mem) : top_(top), mem_(mem) {}

    void drive(const Lite& l) {
        top_->s_axi_ctrl_awvalid = l.awvalid;
        top_->s_axi_ctrl_awaddr = l.awaddr;
        top_->s_axi_ctrl_awprot = 0;
        top_->s_axi_ctrl_wvalid = l.wvalid;
        top_->s_axi_ctrl_wdata = l.wdata;
        top_->s_axi_ctrl_wstrb = 0xF;
        top_->s_axi_ctrl_bready = l.bready;
        top_->s_axi_ctrl_arvalid = l.arvalid;
        top_->s_axi_ctrl_araddr = l.araddr;
        top_->s_axi_ctrl_arprot = 0;
        top_->s_axi_ctrl_rready = l.rready;
    }

    // One cycle outside the video run: source idle, sink ready, the given AXI4-Lite
    // outputs; the memory idle (mem_runs false: its inputs held, READY/VALID low) or
    // running.
    LiteSeen cycle(const Lite& l, bool mem_runs) {
        const unsigned nw = mem_.data_words();
        RIDGEFLOW_AXI_DRIVE(top_, m_axi_, mem_runs ? mem_.outputs() : idle_, nw);
        top_->s_axis_video_tvalid = 0;
        top_->m_axis_flow_tready = 1;
#if RF_HAS_MASK
        top_->m_axis_mask_tready = 1;
#endif
        drive(l);
        top_.settle();
        const LiteSeen s{l.awvalid && top_->s_axi_ctrl_awready, l.wvalid && top_->s_axi_ctrl_wready,
                         l.bready && top_->s_axi_ctrl_bvalid, l.arvalid && top_->s_axi_ctrl_arready,
                         l.rready && top_->s_axi_ctrl_rvalid, top_->s_axi_ctrl_bresp,
                         top_->s_axi_ctrl_rdata, top_->s_axi_ctrl_rresp};
        RIDGEFLOW_AXI_SAMPLE(msig, top_, m_axi_, nw);
        top_.edge();
        if (mem_runs) mem_.tick(msig);
        ++cycles;
        return s;
    }

    uint32_t write(uint32_t addr, uint32_t data, bool mem_runs) {
        Lite l;
        l.awvalid = l.wvalid = l.bready = true;
        l.awaddr = addr;
        l.wdata = data;
        for (int k = 0; k < 1000; ++k) {
            const LiteSeen s = cycle(l, mem_runs);
            if (s.aw) l.awvalid = false;
            if (s.w) l.wvalid = false;
            if (s.b && !l.awvalid && !l.wvalid) return s.bresp;
        }
        die("no AXI4-Lite write response from the sensor");
    }

    uint32_t read(uint32_t addr, bool mem_runs, uint32_t* resp) {
        Lite l;
        l.arvalid = l.rready = true;
        l.araddr = addr;
        for (int k = 0; k < 1000; ++k) {
            const LiteSeen s = cycle(l, mem_runs);
            if (s.ar) l.arvalid = false;
            if (s.r && !l.arvalid) { *resp = s.rresp; return s.rdata; }
        }
        die("no AXI4-Lite read response from the sensor");
    }

    AxiMasterSignals msig;  // the master's signals sampled in the last cycle
    uint64_t cycles = 0;    // cycles run by cycle()

private:
    ModelClock<RfTop>& top_;
    AxiMemory& mem_;
    const AxiSlaveSignals idle_{};
};

}  // namespace

int main(int argc, char** argv) {
    MemArgs margs;
    const VideoArgs args = parse_args(argc, argv, margs);
    const Frames<uint8_t> fr = read_frames<uint8_t>(args.in);
    const uint64_t n = fr.pixels();
    VideoStream<uint8_t> video(fr, args);
    OutputStream flow(n, args.progress), mask(RF_HAS_MASK ? n : 0, 0);

    AxiMemory mem(margs.mem_bytes, RF_AXI_DATA_BYTES, static_cast<unsigned>(margs.mem_latency),
                  static_cast<unsigned>(margs.mem_outstanding));
    if (margs.mem_stall > 0.0) mem.set_stall(margs.mem_stall, margs.mem_seed);
    else mem.set_seed(margs.mem_seed);
    mem.fill(static_cast<uint8_t>(margs.mem_fill));
    const unsigned nw = mem.data_words();

    ModelClock<RfTop> top(argc, argv, args.vcd);
    SideBus side(top, mem);

    // Reset: rst high for reset_cycles rising edges, everything idle.
    RIDGEFLOW_VIDEO_IDLE(top, s_axis_video_, m_axis_flow_);
#if RF_HAS_MASK
    top->m_axis_mask_tready = 0;
#endif
    side.drive(Lite{});
    RIDGEFLOW_AXI_DRIVE(top, m_axi_, AxiSlaveSignals{}, nw);
    top.reset(args.reset_cycles);

    // Set-up (not counted): the frame size register, before the first pixel.
    uint64_t setup_cycles = 0;
    if (margs.frame_w) {
        const uint32_t resp = side.write(
            kFrameSize, static_cast<uint32_t>(margs.frame_w | margs.frame_h << 16), false);
        if (resp != 0) {
            std::fprintf(stderr, "rf_sim: writing frame_size answered %u\n", resp);
            return kExitBadInput;
        }
        setup_cycles = side.cycles;
    }
    side.drive(Lite{});
    top->m_axis_flow_tready = 0;

    uint64_t c = 0, cycles = 0, drain_cycles = 0;
    JsonSummary regs;
    LoopTimer timer;
    timer.start();
    try {
#if RF_HAS_MASK
        uint64_t mask_idle = 0;
#endif
        bool flow_done = n == 0;
        while (true) {
            if (flow_done) {
#if RF_HAS_MASK
                if (mask.count >= flow.count || mask_idle > margs.drain) break;
#else
                break;
#endif
            }
            if (timed_out(c, args.limit, flow.count, n)) return kExitTimeout;
            RIDGEFLOW_AXI_DRIVE(top, m_axi_, mem.outputs(), nw);
            const Pixel<uint8_t> px = video.source(c);
            RIDGEFLOW_VIDEO_DRIVE(top, s_axis_video_, px);
            const bool ready = video.sink_ready(c);
            top->m_axis_flow_tready = ready;
#if RF_HAS_MASK
            top->m_axis_mask_tready = ready;
#endif
            top.settle();
            const bool i_ready = top->s_axis_video_tready;
            const Beat o = RIDGEFLOW_VIDEO_SAMPLE(top, m_axis_flow_);
#if RF_HAS_MASK
            const Beat m = RIDGEFLOW_VIDEO_SAMPLE(top, m_axis_mask_);
#endif
            RIDGEFLOW_AXI_SAMPLE(side.msig, top, m_axi_, nw);
            top.edge();
            mem.tick(side.msig);
            video.input(c, px.valid, i_ready);
            if (!flow_done) {
                flow.beat(c, o, ready);
                if (flow.count == n) {
                    flow_done = true;
                    cycles = c + 1;
                }
            }
#if RF_HAS_MASK
            ++mask_idle;
            if (m.valid && ready) {
                mask.transfer(c, m.data, m.flags);
                mask_idle = 0;
            }
#endif
            if (flow_done && c + 1 > cycles) ++drain_cycles;
            ++c;
        }
        timer.stop();

        // Read the registers back (the memory keeps running: write-backs may still finish).
        for (const auto& r : kReadBack) {
            uint32_t resp = 0;
            const uint32_t v = side.read(r.addr, true, &resp);
            regs.raw(r.name, resp == 0 ? std::to_string(v) : "null");
        }
    } catch (const AxiProtocolError& e) {
        std::fprintf(stderr, "axi: %s\n", e.what());
        return kExitAxiError;
    }
    top.finish();

    write_words(args.out, flow.words);
    if (!margs.mask_out.empty()) write_words(margs.mask_out, mask.words);

    const auto& ms = mem.stats();
    JsonSummary mj;
    mj.add("cycles", ms.cycles).add("ar", ms.ar).add("aw", ms.aw).add("r_beats", ms.r_beats)
        .add("w_beats", ms.w_beats).add("max_reads", ms.max_reads).add("max_writes", ms.max_writes);
    JsonSummary j;
    add_video_stats(j, cycles, video, flow, args.reset_cycles);
    j.add("setup_cycles", setup_cycles).add("drain_cycles", drain_cycles)
        .add("has_mask", RF_HAS_MASK).add("mask_outputs", mask.count)
        .add_cycle("first_mask", mask.first)
        .add_cycles("frame_first_in", video.frame_first)
        .add_cycles("frame_last_in", video.frame_last)
        .add_cycles("out_frame_first", flow.frame_first)
        .add_object("registers", regs).add_object("mem", mj);
    add_loop_timing(j, timer, c);
    j.print();
    return kExitDone;
}
