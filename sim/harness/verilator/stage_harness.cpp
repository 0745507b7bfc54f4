// Generic Verilator testbench for a stage top exported by sim/toolchain/export.py.
//
// Runs the cycle model of sim/harness/pysim_backend.py exactly (same decisions in the
// same order each cycle, same cycle 0, same counters: cycles, pixels, first_in, last_in,
// first_out, blank_cycles, input_stall_cycles, gap_cycles), so that for one seed both
// backends see the same traces and produce the same outputs and stats.  The timing
// model, the files, the progress lines and the summary are harness_core.h's; this file
// has the stage top's ports: s_axis_t* in, m_axis_t* out, the optional frame_width /
// frame_height inputs and error output.
//
//   rf_sim --in FRAMES.bin --out OUTPUT.bin --vblank N --p-in P --p-out P
//          --seed N --limit CYCLES [--reset-cycles N] [--progress N] [--vcd FILE]
//
// FRAMES.bin: data words already masked to the width of s_axis_tdata.  OUTPUT.bin: the
// transfers of m_axis_t*.  Stats: one JSON object on stdout (harness_core.h's keys, and
// error_cycles, the cycles with error high, when the top has error).  --vcd needs a
// model built with --trace (VM_TRACE).  Exit status: 0 done, 2 bad arguments or files,
// 3 timeout (message on stderr).
//
// The model: rf_config.h (written next to the Verilated model by
// sim/harness/verilator_backend.py) includes the model's header and defines
//   RfTop          the Verilated class,
//   RF_HAS_SIZE    1 when the top has frame_width / frame_height,
//   RF_HAS_ERROR   1 when the top has error,
//   RF_SKIP_ICO    see harness_core.h.
//
// A cycle is harness_core.h's; the frame size of the first frame is applied before
// reset, the next frame's after the last pixel of a frame (step 5).  The run ends with
// the last output transfer.

#include <cstdint>

#include "rf_config.h"
#include "harness_core.h"

#ifndef RF_HAS_SIZE
#define RF_HAS_SIZE 0
#endif
#ifndef RF_HAS_ERROR
#define RF_HAS_ERROR 0
#endif

using namespace ridgeflow;

namespace {

void set_frame_size(ModelClock<RfTop>& top, const Frames<uint64_t>& fr, size_t f) {
#if RF_HAS_SIZE
    if (f < fr.count()) {
        top->frame_width = fr.w[f];
        top->frame_height = fr.h[f];
    }
#else
    (void)top, (void)fr, (void)f;
#endif
}

}  // namespace

int main(int argc, char** argv) {
    const VideoArgs args = parse_video_args(
        argc, argv, [](const std::string&, const char*, char**, int&) { return false; });
    const Frames<uint64_t> fr = read_frames<uint64_t>(args.in);
    const uint64_t n = fr.pixels();
    VideoStream<uint64_t> video(fr, args);
    OutputStream out(n, args.progress);
    ModelClock<RfTop> top(argc, argv, args.vcd);

    RIDGEFLOW_VIDEO_IDLE(top, s_axis_, m_axis_);
    set_frame_size(top, fr, 0);
    top.reset(args.reset_cycles);

    uint64_t c = 0;
#if RF_HAS_ERROR
    uint64_t error_cycles = 0;
#endif
    LoopTimer timer;
    timer.start();
    while (out.count < n) {
        if (timed_out(c, args.limit, out.count, n)) return kExitTimeout;
        const Pixel<uint64_t> px = video.source(c);
        RIDGEFLOW_VIDEO_DRIVE(top, s_axis_, px);
        const bool ready = video.sink_ready(c);
        top->m_axis_tready = ready;
        top.settle();
        const bool i_ready = top->s_axis_tready;
        const Beat o = RIDGEFLOW_VIDEO_SAMPLE(top, m_axis_);
#if RF_HAS_ERROR
        error_cycles += top->error ? 1 : 0;
#endif
        top.edge();
        if (video.input(c, px.valid, i_ready)) set_frame_size(top, fr, video.frame());
        out.beat(c, o, ready);
        ++c;
    }
    timer.stop();
    top.finish();

    write_words(args.out, out.words);
    JsonSummary j;
    add_video_stats(j, c, video, out, args.reset_cycles);
    add_loop_timing(j, timer, c);
#if RF_HAS_ERROR
    j.add("error_cycles", error_cycles);
#endif
    j.print();
    return kExitDone;
}
