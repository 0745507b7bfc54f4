// The core every Verilator testbench of sim/harness shares (stage_harness.cpp, one stage
// top; sensor_harness.cpp, the whole sensor with the C++ AXI4 memory of axi_memory.h).
//
// Header-only.  It holds what the two testbenches do alike, so that they differ only in
// their ports and in what they do besides the video stream:
//   - the command line of every testbench (parse_video_args: --in, --out, --vcd, --vblank,
//     --seed, --limit, --reset-cycles, --progress, --p-in, --p-out; a testbench adds its
//     own options through a callback) and its errors (die: exit status 2);
//   - the frame file (read_frames) and the output files (write_words);
//   - the video source and sink of the timing model of sim/harness/pysim_backend.py
//     (VideoStream: vertical blanking of vblank * W cycles after each frame, input gaps
//     and output back-pressure from the seeded StallPattern of stall.h, and the counters
//     cycles, pixels, first_in, last_in, first_out, blank_cycles, input_stall_cycles,
//     gap_cycles of both backends);
//   - the recording of an output stream with its sof / eol flags, with the progress
//     lines on stderr (OutputStream);
//   - the model's clock, reset and waveform (ModelClock), the timeout, the timing of the
//     cycle loop (LoopTimer) and the JSON summary on stdout (JsonSummary,
//     add_video_stats, add_loop_timing).
//
// Frame file (little-endian uint64): number of frames, then per frame W, H and W*H data
// words (row-major).  Output file: per output transfer two uint64, the data word and the
// flags (bit 0 = TUSER / sof, bit 1 = TLAST / eol).  Progress: with --progress N a line
// "progress K TOTAL" on stderr (flushed) each time K, the output transfers of the
// stream that ends the run, passes another multiple of N.  Exit status: 0 done,
// 2 bad arguments or files, 3 timeout ("timeout: ..." on stderr); the sensor's testbench
// adds 4 (an AXI protocol error).
//
// One cycle c of a testbench (c = 0 is the first cycle after reset), clk low at entry:
//   1. source: VideoStream::source(c): during vertical blanking count it down; else if a
//      pixel waits, a gap when pattern.gap(c), else present it (valid = 1);
//      RIDGEFLOW_VIDEO_DRIVE puts it on the input stream's ports;
//   2. sink: ready = VideoStream::sink_ready(c) (!pattern.hold(c)) on the output's tready;
//   3. ModelClock::settle() (clk low, eval), sample the ports (RIDGEFLOW_VIDEO_SAMPLE);
//   4. ModelClock::edge() (the rising edge; see RF_SKIP_ICO);
//   5. account: VideoStream::input(c, valid, tready) advances the source (true after a
//      frame's last pixel: blanking starts, the next frame is frame()); an output transfer
//      (tvalid & ready) goes to OutputStream::transfer, tvalid & !ready to hold().
// Before cycle 0, ModelClock::reset holds rst high for --reset-cycles edges (the
// testbench holds its inputs idle, RIDGEFLOW_VIDEO_IDLE); the registers then hold their
// initial values, as at the start of Amaranth's simulator.  VCD times are in ps, one
// cycle 10 ns (inputs change at the falling edge, 5 ns before the rising one).
//
// RF_SKIP_ICO (rf_config.h, written by sim/harness/verilator_backend.py): 1 when the
// model's input-combinational region can be told to skip (the generated trigger is
// patched to read rf_skip_ico, defined here): the rising-edge eval() changes only clk, so
// re-running the logic fed by the other inputs there is redundant.  Include rf_config.h
// before this header.
#ifndef RIDGEFLOW_HARNESS_CORE_H
#define RIDGEFLOW_HARNESS_CORE_H

#include <chrono>
#include <cinttypes>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <ctime>
#include <memory>
#include <string>
#include <vector>

#include "verilated.h"
#if VM_TRACE
#include "verilated_vcd_c.h"
#endif

#include "stall.h"

#ifndef RF_SKIP_ICO
#define RF_SKIP_ICO 0
#endif
#if RF_SKIP_ICO
// Read by the patched ___eval_triggers__ico of the model.
bool rf_skip_ico = false;
#endif

namespace ridgeflow {

enum : int { kExitDone = 0, kExitBadInput = 2, kExitTimeout = 3 };

// --- command line and files -------------------------------------------------------------

[[noreturn]] inline void die(const char* msg, const char* arg = "") {
    std::fprintf(stderr, "rf_sim: %s%s\n", msg, arg);
    std::exit(kExitBadInput);
}

inline uint64_t parse_u64(const char* s) {
    char* end = nullptr;
    unsigned long long v = std::strtoull(s, &end, 0);
    if (!*s || *end || *s == '-') die("not an unsigned integer: ", s);
    return v;
}

inline double parse_double(const char* s) {
    char* end = nullptr;
    double v = std::strtod(s, &end);  // accepts Python's float.hex() exactly
    if (!*s || *end) die("not a number: ", s);
    return v;
}

inline bool is_probability(double p) { return p >= 0.0 && p < 1.0; }

// The options of every testbench.
struct VideoArgs {
    std::string in, out, vcd;
    uint64_t vblank = 10, seed = 0, limit = 0, reset_cycles = 2, progress = 0;
    double p_in = 0.0, p_out = 0.0;
};

// Parses the command line: the options of VideoArgs, and any other through
// extra(option, value, argv, k), which returns false for an option it does not know (it
// may take further values with argv[++k], checking k + 1 < argc itself).  Checks the
// common options (--in, --out and --limit required, stall probabilities in [0, 1),
// --vcd only with a trace build).  Arguments starting with +verilator are Verilator's.
template <class Extra>
VideoArgs parse_video_args(int argc, char** argv, Extra&& extra) {
    VideoArgs a;
    bool have_limit = false;
    for (int k = 1; k < argc; ++k) {
        const std::string opt = argv[k];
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
        else if (!extra(opt, v, argv, k)) die("unknown option ", opt.c_str());
    }
    if (a.in.empty() || a.out.empty() || !have_limit) die("--in, --out and --limit are required");
    if (!is_probability(a.p_in) || !is_probability(a.p_out))
        die("stall probabilities must be in [0, 1)");
#if !VM_TRACE
    if (!a.vcd.empty()) die("--vcd needs a model built with --trace");
#endif
    return a;
}

// The frames of the input file, as words of type Word (uint64_t, or uint8_t for 8-bit
// pixels: the low bits of each word).
template <class Word>
struct Frames {
    std::vector<Word> words;          // data words of all frames, in order
    std::vector<uint8_t> flags;       // bit 0 sof, bit 1 eol
    std::vector<uint64_t> frame_end;  // cumulative pixel counts
    std::vector<uint64_t> w, h;
    uint64_t pixels() const { return words.size(); }
    size_t count() const { return w.size(); }
};

template <class Word>
Frames<Word> read_frames(const std::string& path) {
    Frames<Word> f;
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
        for (uint64_t j = 0; j < n; ++j) f.words[total + j] = static_cast<Word>(buf[j]);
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

inline void write_words(const std::string& path, const std::vector<uint64_t>& v) {
    FILE* fo = std::fopen(path.c_str(), "wb");
    if (!fo) die("cannot write ", path.c_str());
    if (!v.empty() && std::fwrite(v.data(), 8, v.size(), fo) != v.size())
        die("cannot write ", path.c_str());
    std::fclose(fo);
}

// --- the video stream's timing model ----------------------------------------------------

// What the source presents in one cycle.
template <class Word>
struct Pixel {
    bool valid = false;
    Word data = 0;
    bool sof = false, eol = false;
};

// What an output stream showed in one cycle (sampled before the edge).
struct Beat {
    bool valid;
    uint64_t data, flags;  // flags: bit 0 sof (TUSER), bit 1 eol (TLAST)
};

// The source and the sink of the video stream (steps 1, 2 and 5 of a cycle) and the
// counters of the timing model.
template <class Word>
class VideoStream {
public:
    VideoStream(const Frames<Word>& frames, const VideoArgs& args)
        : frame_first(frames.count(), -1), frame_last(frames.count(), -1), fr_(frames),
          pattern_(args.p_in, args.p_out, args.seed), vblank_(args.vblank) {}

    // Step 1 of cycle c: the pixel the source presents (valid = 0: blanking, a gap, or
    // no pixel left).
    Pixel<Word> source(uint64_t c) {
        Pixel<Word> p;
        if (blank_ > 0) {
            --blank_;
            ++blank_cycles_;
        } else if (k_ < fr_.pixels()) {
            if (pattern_.gap(c)) {
                ++gap_cycles;
            } else {
                p.valid = true;
                p.data = fr_.words[k_];
                p.sof = fr_.flags[k_] & 1;
                p.eol = (fr_.flags[k_] >> 1) & 1;
            }
        }
        return p;
    }

    // Step 2 of cycle c: the sink's ready.
    bool sink_ready(uint64_t c) const { return !pattern_.hold(c); }

    // Step 5 of cycle c: account the input handshake (the source presented a pixel when
    // `valid`, the design's tready was `ready`).  True when the transfer ended a frame:
    // the vertical blanking starts and frame() is the next frame.
    bool input(uint64_t c, bool valid, bool ready) {
        if (!valid) return false;
        if (!ready) {
            ++input_stall_cycles;
            return false;
        }
        const int64_t ci = static_cast<int64_t>(c);
        if (first_in < 0) first_in = ci;
        last_in = ci;
        if (frame_first[f_idx_] < 0) frame_first[f_idx_] = ci;
        frame_last[f_idx_] = ci;
        blank_at_last = blank_cycles_;
        ++k_;
        if (k_ != fr_.frame_end[f_idx_]) return false;
        blank_ = vblank_ * fr_.w[f_idx_];
        ++f_idx_;
        return true;
    }

    size_t frame() const { return f_idx_; }  // the frame being sent (count() when done)
    uint64_t pixels() const { return k_; }   // accepted input pixels

    // Counters: first / last accepted pixel (-1: none), cycles of input gaps and of valid
    // without ready, and the blanking cycles up to the last accepted pixel.
    int64_t first_in = -1, last_in = -1;
    uint64_t gap_cycles = 0, input_stall_cycles = 0, blank_at_last = 0;
    std::vector<int64_t> frame_first, frame_last;  // per input frame

private:
    const Frames<Word>& fr_;
    StallPattern pattern_;
    uint64_t vblank_, k_ = 0, blank_ = 0, blank_cycles_ = 0;
    size_t f_idx_ = 0;
};

// The transfers of one output stream, recorded for the output file; with `progress`
// (the --progress interval, 0 for none) a progress line on stderr every `progress`
// transfers, of `total`.
class OutputStream {
public:
    OutputStream(uint64_t total, uint64_t progress)
        : total_(total), every_(progress), next_(progress ? progress : UINT64_MAX) {
        words.reserve(2 * total);
    }

    // A transfer (tvalid & ready) in cycle c.
    void transfer(uint64_t c, uint64_t data, uint64_t flags) {
        const int64_t ci = static_cast<int64_t>(c);
        if (first < 0) first = ci;
        if (flags & 1) frame_first.push_back(ci);
        words.push_back(data);
        words.push_back(flags);
        ++count;
        if (count >= next_) {
            std::fprintf(stderr, "progress %" PRIu64 " %" PRIu64 "\n", count, total_);
            std::fflush(stderr);
            next_ += every_;
        }
    }
    // The beat of one cycle, sampled before the edge, with the sink's ready.
    void beat(uint64_t c, const Beat& b, bool ready) {
        if (!b.valid) return;
        if (ready) transfer(c, b.data, b.flags);
        else ++hold_cycles;
    }

    std::vector<uint64_t> words;       // data word, flags per transfer
    uint64_t count = 0;                // transfers
    int64_t first = -1;                // cycle of the first transfer (-1: none)
    uint64_t hold_cycles = 0;          // cycles with tvalid high and ready low
    std::vector<int64_t> frame_first;  // cycle of each sof transfer

private:
    uint64_t total_, every_, next_;
};

// The timeout: true (after the message on stderr) when cycle c is past --limit.
inline bool timed_out(uint64_t c, uint64_t limit, uint64_t outputs, uint64_t total) {
    if (c <= limit) return false;
    std::fprintf(stderr, "timeout: %" PRIu64 " of %" PRIu64 " output pixels after %" PRIu64
                 " cycles\n", outputs, total, c);
    return true;
}

// Put the source's pixel on the input stream P##t* (TDATA, TUSER = sof, TLAST = eol,
// TVALID; the payload is left as it was when no pixel is presented).
#define RIDGEFLOW_VIDEO_DRIVE(top, P, px)             \
    do {                                              \
        const auto& px_ = (px);                       \
        if (px_.valid) {                              \
            (top)->P##tdata = px_.data;               \
            (top)->P##tuser = px_.sof;                \
            (top)->P##tlast = px_.eol;                \
        }                                             \
        (top)->P##tvalid = px_.valid;                 \
    } while (0)

// The beat of the output stream P##t* (after settle()).
#define RIDGEFLOW_VIDEO_SAMPLE(top, P)                                        \
    (::ridgeflow::Beat{(top)->P##tvalid != 0,                                 \
                       static_cast<uint64_t>((top)->P##tdata),                \
                       static_cast<uint64_t>((top)->P##tuser) |               \
                           (static_cast<uint64_t>((top)->P##tlast) << 1)})

// Input stream IN##t* idle with zero payload, output stream OUT##t* not ready (reset).
#define RIDGEFLOW_VIDEO_IDLE(top, IN, OUT) \
    do {                                   \
        (top)->IN##tvalid = 0;             \
        (top)->IN##tdata = 0;              \
        (top)->IN##tuser = 0;              \
        (top)->IN##tlast = 0;              \
        (top)->OUT##tready = 0;            \
    } while (0)

// --- the model: clock, reset, waveform -------------------------------------------------

// The Verilated model with its clock `clk`, reset `rst` and optional VCD.
template <class Top>
class ModelClock {
public:
    ModelClock(int argc, char** argv, const std::string& vcd)
        : ctx_(std::make_unique<VerilatedContext>()) {
        ctx_->commandArgs(argc, argv);
        top_ = std::make_unique<Top>(ctx_.get(), "TOP");
#if VM_TRACE
        if (!vcd.empty()) {
            ctx_->traceEverOn(true);
            tfp_ = std::make_unique<VerilatedVcdC>();
            top_->trace(tfp_.get(), 99);
            tfp_->open(vcd.c_str());
        }
#else
        (void)vcd;
#endif
    }

    Top* operator->() { return top_.get(); }

    // rst high for `cycles` rising edges (none: rst low), then low; clk low at the end.
    // The testbench sets its inputs idle before.
    void reset(uint64_t cycles) {
        top_->clk = 0;
        top_->rst = cycles ? 1 : 0;
        top_->eval();
        for (uint64_t r = 0; r < cycles; ++r) {
            dump();
            t_ += kHalf;
            top_->clk = 1;
            top_->eval();
            dump();
            t_ += kHalf;
            top_->clk = 0;
            top_->eval();
        }
        top_->rst = 0;
    }

    // Step 3: clk low, the inputs of this cycle settle.
    void settle() {
        top_->clk = 0;
        top_->eval();
        dump();
    }

    // Step 4: the rising edge; then half a period to the next cycle.
    void edge() {
        t_ += kHalf;
        top_->clk = 1;
#if RF_SKIP_ICO
        rf_skip_ico = true;  // only clk changed since the settle eval
        top_->eval();
        rf_skip_ico = false;
#else
        top_->eval();
#endif
        dump();
        t_ += kHalf;
    }

    // After the last cycle: clk low, the waveform closed, the model finalised.
    void finish() {
        top_->clk = 0;
        top_->eval();
        dump();
#if VM_TRACE
        if (tfp_) tfp_->close();
#endif
        top_->final();
    }

private:
    static constexpr uint64_t kHalf = 5000;  // half a 10 ns period in VCD units (1 ps)
    void dump() {
#if VM_TRACE
        if (tfp_) tfp_->dump(t_);
#endif
    }
    std::unique_ptr<VerilatedContext> ctx_;
    std::unique_ptr<Top> top_;
#if VM_TRACE
    std::unique_ptr<VerilatedVcdC> tfp_;
#endif
    uint64_t t_ = 0;
};

// --- statistics ---------------------------------------------------------------------------

// Wall-clock and CPU time of the cycle loop.
class LoopTimer {
public:
    void start() {
        clock_gettime(CLOCK_PROCESS_CPUTIME_ID, &cpu0_);
        t0_ = std::chrono::steady_clock::now();
    }
    void stop() {
        t1_ = std::chrono::steady_clock::now();
        clock_gettime(CLOCK_PROCESS_CPUTIME_ID, &cpu1_);
    }
    double seconds() const { return std::chrono::duration<double>(t1_ - t0_).count(); }
    double cpu_seconds() const {
        return (cpu1_.tv_sec - cpu0_.tv_sec) + 1e-9 * (cpu1_.tv_nsec - cpu0_.tv_nsec);
    }

private:
    std::timespec cpu0_{}, cpu1_{};
    std::chrono::steady_clock::time_point t0_, t1_;
};

// A JSON object written key by key (the summary on stdout, and its nested objects).
class JsonSummary {
public:
    JsonSummary& add(const char* key, uint64_t v) { return raw(key, std::to_string(v)); }
    // -1 is null (a cycle that never came).
    JsonSummary& add_cycle(const char* key, int64_t v) { return raw(key, cycle(v)); }
    JsonSummary& add_cycles(const char* key, const std::vector<int64_t>& v) {
        std::string s = "[";
        for (size_t i = 0; i < v.size(); ++i) s += (i ? ", " : "") + cycle(v[i]);
        return raw(key, s + "]");
    }
    JsonSummary& add_double(const char* key, double v, const char* fmt) {
        char buf[64];
        std::snprintf(buf, sizeof buf, fmt, v);
        return raw(key, buf);
    }
    JsonSummary& add_object(const char* key, const JsonSummary& o) { return raw(key, o.str()); }
    JsonSummary& raw(const char* key, const std::string& value) {
        body_ += (body_.empty() ? "\"" : ", \"") + std::string(key) + "\": " + value;
        return *this;
    }
    std::string str() const { return "{" + body_ + "}"; }
    void print() const { std::printf("%s\n", str().c_str()); }

private:
    static std::string cycle(int64_t v) { return v < 0 ? std::string("null") : std::to_string(v); }
    std::string body_;
};

// The counters of the timing model, as both backends compute them: `cycles` to the end of
// the run (the last output transfer of `out`), `pixels`, `first_in`, `last_in`,
// `first_out`, `blank_cycles` (up to the last accepted pixel), `input_stall_cycles`,
// `gap_cycles`; and `outputs`, `output_hold_cycles`, `reset_cycles`.
template <class Word>
void add_video_stats(JsonSummary& j, uint64_t cycles, const VideoStream<Word>& video,
                     const OutputStream& out, uint64_t reset_cycles) {
    j.add("cycles", cycles).add("pixels", video.pixels())
        .add_cycle("first_in", video.first_in).add_cycle("last_in", video.last_in)
        .add_cycle("first_out", out.first).add("blank_cycles", video.blank_at_last)
        .add("input_stall_cycles", video.input_stall_cycles).add("gap_cycles", video.gap_cycles)
        .add("outputs", out.count).add("output_hold_cycles", out.hold_cycles)
        .add("reset_cycles", reset_cycles);
}

// The speed of the cycle loop: `sim_seconds` (wall clock), `sim_cpu_seconds`,
// `sim_cycles_per_s` (`loop_cycles`, every cycle the loop ran, per wall-clock second),
// `skip_ico` (RF_SKIP_ICO).
inline void add_loop_timing(JsonSummary& j, const LoopTimer& timer, uint64_t loop_cycles) {
    const double secs = timer.seconds();
    j.add_double("sim_seconds", secs, "%.9g")
        .add_double("sim_cpu_seconds", timer.cpu_seconds(), "%.9g")
        .add_double("sim_cycles_per_s", secs > 0 ? loop_cycles / secs : 0.0, "%.6g")
        .add("skip_ico", RF_SKIP_ICO);
}

}  // namespace ridgeflow

#endif
