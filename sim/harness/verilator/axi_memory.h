// AXI4 slave memory for C++ (Verilator) harnesses: the twin of sim/harness/axi_memory_model.py.
//
// Header-only.  One AxiMemory answers one AXI4 master port (full AXI4: AW/W/B/AR/R,
// INCR bursts of full-width beats) from a byte array, with a read latency, limits on
// outstanding bursts, seeded random stalls, and protocol checks that throw
// ridgeflow::AxiProtocolError (uncaught: the harness stops with the message):
//   - AxBURST must be INCR, AxSIZE the bus width, addresses aligned and inside the memory;
//   - no burst may cross a 4 KB boundary;
//   - AxVALID / WVALID held, with a stable payload, until READY;
//   - WLAST on exactly the last beat of each burst (AxLEN + 1 beats).
//
// Timing, identical to the Python model (cycle c counted from 0, the first tick):
//   - a read burst accepted at the edge ending cycle c (ARVALID & ARREADY in cycle c)
//     presents its first R beat at the earliest in cycle c + 1 + read_latency, then one
//     beat per cycle; its data is read from memory at acceptance;
//   - a write's data goes to memory when its B response is first presented, at the
//     earliest c + 1 + write_latency after its WLAST transfer in cycle c (a read sees a
//     write only when issued after the write's B: AXI's weakest guarantee);
//   - at most max_outstanding read bursts (accepted, not fully returned) and
//     max_outstanding_writes write bursts (AW accepted, B not yet taken): ARREADY /
//     AWREADY low at the limit; WREADY only while an accepted AW waits for data;
//   - in order, or with set_reorder(true) in any order between IDs (beats of different
//     IDs interleaved, in order within an ID);
//   - stall: probability of ARREADY/AWREADY/WREADY low in a cycle, and of a new R beat or
//     B response being held back in a cycle.
// Random decisions are uniform(seed, stream, cycle) of stall.h (streams 16..22), as in
// the Python model: given the same master behaviour, both models drive the same values
// cycle for cycle (the random initial fill differs; fill(byte) is the same).
//
// Calling convention (one call of tick() per rising clock edge):
//
//   ridgeflow::AxiMemory mem(1 << 24, 32);          // 16 MB, 256-bit bus (32 bytes)
//   ridgeflow::AxiMasterSignals m;
//   // each clock cycle, clk low at entry:
//   RIDGEFLOW_AXI_DRIVE(top, axi___05F, mem.outputs(), mem.data_words());  // 1. slave outputs
//   ...drive the other inputs of this cycle...
//   top->eval();                                                          // 2. settle
//   RIDGEFLOW_AXI_SAMPLE(m, top, axi___05F, mem.data_words());             // 3. master outputs
//   top->clk = 1; top->eval();                                            // 4. rising edge
//   mem.tick(m);                                                          // 5. handshakes
//   top->clk = 0; top->eval();
//
// Step 5 takes the master's signals as they were just before the edge (step 3) and the
// slave's outputs presented in that cycle (step 1: a transfer happens where both VALID
// and READY were high), and computes the outputs of the next cycle: the slave's outputs
// change only in tick(), like registers.  `axi___05F` is the Verilator spelling of the
// Amaranth port prefix `axi__` (a component member `axi`); wide data ports (VlWide) and
// narrow ones (CData..QData) are both handled by axi_get_wide / axi_set_wide.
// Hold the model's inputs at 0 (AxiMasterSignals{}) while the design is in reset, or
// call tick() only from the first cycle after reset.
#ifndef RIDGEFLOW_AXI_MEMORY_H
#define RIDGEFLOW_AXI_MEMORY_H

#include <cstddef>
#include <cstdint>
#include <cstdio>
#include <cstring>
#include <list>
#include <stdexcept>
#include <string>
#include <type_traits>
#include <vector>

#include "stall.h"

namespace ridgeflow {

class AxiProtocolError : public std::logic_error {
public:
    using std::logic_error::logic_error;
};

enum : uint64_t {
    AXI_STREAM_AR = 16, AXI_STREAM_AW = 17, AXI_STREAM_W = 18, AXI_STREAM_R = 19,
    AXI_STREAM_B = 20, AXI_STREAM_R_PICK = 21, AXI_STREAM_B_PICK = 22,
};

constexpr unsigned kAxiMaxWords = 32;  // up to 1024-bit data buses

// The master's outputs (sampled just before a rising edge).  Data as little-endian
// 32-bit words (word 0 = bits 31..0), as Verilator stores wide signals.
struct AxiMasterSignals {
    bool arvalid = false;
    uint64_t araddr = 0;
    uint32_t arlen = 0, arsize = 0, arburst = 0, arid = 0;
    bool awvalid = false;
    uint64_t awaddr = 0;
    uint32_t awlen = 0, awsize = 0, awburst = 0, awid = 0;
    bool wvalid = false;
    uint32_t wdata[kAxiMaxWords] = {};
    uint64_t wstrb = 0;
    bool wlast = false;
    bool rready = false, bready = false;
};

// The slave's outputs for the current cycle.
struct AxiSlaveSignals {
    bool arready = false, awready = false, wready = false;
    bool rvalid = false;
    uint32_t rdata[kAxiMaxWords] = {};
    uint32_t rid = 0, rresp = 0;
    bool rlast = false;
    bool bvalid = false;
    uint32_t bid = 0, bresp = 0;
};

struct AxiMemoryStats {
    uint64_t cycles = 0, ar = 0, aw = 0, r_beats = 0, w_beats = 0;
    uint64_t max_reads = 0, max_writes = 0;
};

// Copy a Verilator signal (CData/SData/IData/QData or VlWide<N>) to / from 32-bit words.
template <class T>
inline void axi_get_wide(uint32_t* dst, const T& v, unsigned nwords) {
    if constexpr (std::is_integral<T>::value) {
        uint64_t x = static_cast<uint64_t>(v);
        for (unsigned k = 0; k < nwords; ++k) dst[k] = k < 2 ? static_cast<uint32_t>(x >> (32 * k)) : 0;
    } else {
        for (unsigned k = 0; k < nwords; ++k) dst[k] = v[k];
    }
}

template <class T>
inline void axi_set_wide(T& v, const uint32_t* src, unsigned nwords) {
    if constexpr (std::is_integral<T>::value) {
        uint64_t x = src[0];
        if (nwords > 1) x |= static_cast<uint64_t>(src[1]) << 32;
        v = static_cast<T>(x);
    } else {
        for (unsigned k = 0; k < nwords; ++k) v[k] = src[k];
    }
}

class AxiMemory {
public:
    // size_bytes: memory from address 0; data_bytes: bytes per beat (power of two, 1..128).
    AxiMemory(size_t size_bytes, unsigned data_bytes, unsigned read_latency = 32,
              unsigned max_outstanding = 8)
        : mem_(size_bytes, 0), db_(data_bytes), read_latency_(read_latency),
          write_latency_(read_latency), max_reads_(max_outstanding),
          max_writes_(max_outstanding) {
        if (data_bytes == 0 || data_bytes > 4 * kAxiMaxWords || (data_bytes & (data_bytes - 1)))
            throw std::invalid_argument("AxiMemory: data_bytes must be a power of two, 1..128");
        nwords_ = (data_bytes + 3) / 4;
        set_seed(0);
    }
    AxiMemory(const AxiMemory&) = delete;             // holds iterators into its queues
    AxiMemory& operator=(const AxiMemory&) = delete;

    // Configuration (before the first tick).
    void set_write_latency(unsigned cycles) { write_latency_ = cycles; }
    void set_max_outstanding_writes(unsigned n) { max_writes_ = n; }
    void set_stall(double p, uint64_t seed) {
        if (!(p >= 0.0 && p < 1.0)) throw std::invalid_argument("AxiMemory: stall must be in [0, 1)");
        stall_ = p;
        set_seed(seed);
    }
    void set_seed(uint64_t seed) { s_ = splitmix64(seed); }
    void set_reorder(bool on) { reorder_ = on; }
    void fill(uint8_t byte) { std::memset(mem_.data(), byte, mem_.size()); }
    void fill_random(uint64_t seed) {
        uint64_t x = seed;
        for (size_t k = 0; k < mem_.size(); ++k) {
            if (k % 8 == 0) x = splitmix64(x);
            mem_[k] = static_cast<uint8_t>(x >> (8 * (k % 8)));
        }
    }

    // Memory access.
    uint8_t* data() { return mem_.data(); }
    size_t size() const { return mem_.size(); }
    void read(uint64_t addr, void* dst, size_t n) const { check_range(addr, n); std::memcpy(dst, &mem_[addr], n); }
    void write(uint64_t addr, const void* src, size_t n) { check_range(addr, n); std::memcpy(&mem_[addr], src, n); }

    unsigned data_bytes() const { return db_; }
    unsigned data_words() const { return nwords_; }
    uint64_t cycle() const { return cycle_; }
    const AxiMemoryStats& stats() const { return stats_; }
    unsigned reads_outstanding() const { return static_cast<unsigned>(reads_.size()); }
    unsigned writes_outstanding() const { return writes_out_; }

    // The slave's outputs for the current cycle (drive them before the edge).
    const AxiSlaveSignals& outputs() {
        if (!driven_) drive(0);
        return out_;
    }

    // One rising edge: m = the master's signals just before it.
    void tick(const AxiMasterSignals& m) {
        if (!driven_) drive(0);
        const uint64_t c = cycle_;
        // Valid held, payload stable until ready.
        if (ar_hold_ && (!m.arvalid || !same_a(m.araddr, m.arlen, m.arsize, m.arburst, m.arid, ar_held_)))
            fail("AR changed or dropped before ARREADY", c);
        if (aw_hold_ && (!m.awvalid || !same_a(m.awaddr, m.awlen, m.awsize, m.awburst, m.awid, aw_held_)))
            fail("AW changed or dropped before AWREADY", c);
        if (w_hold_ && (!m.wvalid || m.wstrb != w_held_.wstrb || m.wlast != w_held_.wlast ||
                        std::memcmp(m.wdata, w_held_.wdata, 4 * nwords_) != 0))
            fail("W changed or dropped before WREADY", c);
        ar_hold_ = m.arvalid && !out_.arready;
        if (ar_hold_) ar_held_ = {m.araddr, m.arlen, m.arsize, m.arburst, m.arid};
        aw_hold_ = m.awvalid && !out_.awready;
        if (aw_hold_) aw_held_ = {m.awaddr, m.awlen, m.awsize, m.awburst, m.awid};
        w_hold_ = m.wvalid && !out_.wready;
        if (w_hold_) w_held_ = m;

        if (m.arvalid && out_.arready) {
            check_burst("AR", c, m.araddr, m.arlen, m.arsize, m.arburst);
            Burst b;
            b.id = m.arid; b.addr = m.araddr; b.len = m.arlen;
            b.ready = c + 1 + read_latency_;
            b.data.assign(static_cast<size_t>(m.arlen + 1) * nwords_, 0);
            for (uint32_t k = 0; k <= m.arlen; ++k)
                std::memcpy(&b.data[k * nwords_], &mem_[m.araddr + uint64_t(k) * db_], db_);
            reads_.push_back(std::move(b));
            ++stats_.ar;
            if (reads_.size() > stats_.max_reads) stats_.max_reads = reads_.size();
        }
        if (m.awvalid && out_.awready) {
            check_burst("AW", c, m.awaddr, m.awlen, m.awsize, m.awburst);
            Burst b;
            b.id = m.awid; b.addr = m.awaddr; b.len = m.awlen;
            awq_.push_back(std::move(b));
            ++writes_out_;
            ++stats_.aw;
            if (writes_out_ > stats_.max_writes) stats_.max_writes = writes_out_;
        }
        if (m.wvalid && out_.wready) {
            Burst& b = awq_.front();
            const bool is_last = b.beat == b.len;
            if (m.wlast != is_last)
                fail("WLAST " + std::to_string(int(m.wlast)) + " on beat " + std::to_string(b.beat) +
                     " of a " + std::to_string(b.len + 1) + "-beat burst (addr " + hex(b.addr) + ")", c);
            b.data.insert(b.data.end(), m.wdata, m.wdata + nwords_);
            b.strb.push_back(m.wstrb);
            ++b.beat;
            ++stats_.w_beats;
            if (is_last) {
                b.ready = c + 1 + write_latency_;
                bq_.push_back(std::move(b));
                awq_.pop_front();
            }
        }
        if (out_.rvalid && m.rready) {
            ++stats_.r_beats;
            if (r_cur_->beat == r_cur_->len) reads_.erase(r_cur_);
            else ++r_cur_->beat;
            r_cur_ = reads_.end();
        }
        if (out_.bvalid && m.bready) {
            bq_.erase(b_cur_);
            b_cur_ = bq_.end();
            --writes_out_;
        }
        ++cycle_;
        stats_.cycles = cycle_;
        drive(cycle_);
    }

private:
    struct Burst {
        uint32_t id = 0, len = 0, beat = 0;
        uint64_t addr = 0, ready = 0;
        std::vector<uint32_t> data;   // beats of nwords_ words
        std::vector<uint64_t> strb;   // write strobes per beat
    };
    struct AHeld { uint64_t addr; uint32_t len, size, burst, id; };
    using Queue = std::list<Burst>;

    static bool same_a(uint64_t addr, uint32_t len, uint32_t size, uint32_t burst, uint32_t id,
                       const AHeld& h) {
        return addr == h.addr && len == h.len && size == h.size && burst == h.burst && id == h.id;
    }
    static std::string hex(uint64_t v) {
        char buf[32];
        std::snprintf(buf, sizeof buf, "0x%llx", static_cast<unsigned long long>(v));
        return buf;
    }
    [[noreturn]] static void fail(const std::string& what, uint64_t cycle) {
        throw AxiProtocolError("AxiMemory: " + what + " at cycle " + std::to_string(cycle));
    }
    void check_range(uint64_t addr, size_t n) const {
        if (addr + n > mem_.size()) throw std::out_of_range("AxiMemory: access beyond the memory");
    }
    void check_burst(const char* kind, uint64_t c, uint64_t addr, uint32_t len, uint32_t size,
                     uint32_t burst) const {
        const std::string where = std::string(kind) + " burst (addr " + hex(addr) + ", len " +
                                  std::to_string(len) + ")";
        if (burst != 1) fail(where + ": " + kind + "BURST " + std::to_string(burst) + " is not INCR (1)", c);
        if ((1u << size) != db_)
            fail(where + ": " + kind + "SIZE " + std::to_string(size) + " is not the bus width (" +
                 std::to_string(db_) + " bytes)", c);
        if (addr % db_) fail(where + ": address not aligned to " + std::to_string(db_) + " bytes", c);
        const uint64_t nbytes = uint64_t(len + 1) * db_;
        if (addr % 4096 + nbytes > 4096)
            fail(where + ": crosses a 4 KB boundary (" + std::to_string(addr % 4096) + " + " +
                 std::to_string(nbytes) + " > 4096)", c);
        if (addr + nbytes > mem_.size())
            fail(where + ": beyond the memory (" + std::to_string(mem_.size()) + " bytes)", c);
    }
    double u(uint64_t stream, uint64_t c) const {
        const uint64_t x = splitmix64(s_ ^ (stream << 56) ^ c);
        return static_cast<double>(x >> 11) / 9007199254740992.0;  // 2^53
    }
    bool stalled(uint64_t stream, uint64_t c) const { return stall_ > 0.0 && u(stream, c) < stall_; }

    Queue::iterator pick(Queue& q, uint64_t c, uint64_t stream) {
        if (q.empty()) return q.end();
        if (!reorder_) return q.front().ready <= c ? q.begin() : q.end();
        std::vector<Queue::iterator> heads;
        std::vector<uint32_t> seen;
        for (auto it = q.begin(); it != q.end(); ++it) {
            bool dup = false;
            for (uint32_t id : seen) dup |= id == it->id;
            if (dup) continue;
            seen.push_back(it->id);
            if (it->ready <= c) heads.push_back(it);
        }
        if (heads.empty()) return q.end();
        if (heads.size() == 1) return heads[0];
        return heads[static_cast<size_t>(u(stream, c) * static_cast<double>(heads.size()))];
    }

    void drive(uint64_t c) {
        driven_ = true;
        out_.arready = reads_.size() < max_reads_ && !stalled(AXI_STREAM_AR, c);
        out_.awready = writes_out_ < max_writes_ && !stalled(AXI_STREAM_AW, c);
        out_.wready = !awq_.empty() && !stalled(AXI_STREAM_W, c);
        if (r_cur_ == reads_.end() && !stalled(AXI_STREAM_R, c)) r_cur_ = pick(reads_, c, AXI_STREAM_R_PICK);
        if (r_cur_ != reads_.end()) {
            out_.rvalid = true;
            out_.rid = r_cur_->id;
            out_.rresp = 0;
            out_.rlast = r_cur_->beat == r_cur_->len;
            std::memcpy(out_.rdata, &r_cur_->data[r_cur_->beat * nwords_], 4 * nwords_);
        } else {
            out_.rvalid = false;
        }
        if (b_cur_ == bq_.end() && !stalled(AXI_STREAM_B, c)) {
            b_cur_ = pick(bq_, c, AXI_STREAM_B_PICK);
            if (b_cur_ != bq_.end()) commit(*b_cur_);  // the write becomes visible
        }
        if (b_cur_ != bq_.end()) {
            out_.bvalid = true;
            out_.bid = b_cur_->id;
            out_.bresp = 0;
        } else {
            out_.bvalid = false;
        }
    }

    void commit(const Burst& b) {
        for (size_t k = 0; k < b.strb.size(); ++k) {
            const uint8_t* src = reinterpret_cast<const uint8_t*>(&b.data[k * nwords_]);
            uint8_t* dst = &mem_[b.addr + k * db_];
            const uint64_t strb = b.strb[k];
            for (unsigned j = 0; j < db_; ++j)
                if (j >= 64 || (strb >> j) & 1) dst[j] = src[j];
        }
    }

    std::vector<uint8_t> mem_;
    unsigned db_, nwords_ = 1;
    unsigned read_latency_, write_latency_, max_reads_, max_writes_;
    double stall_ = 0.0;
    bool reorder_ = false;
    uint64_t s_ = 0;
    uint64_t cycle_ = 0;
    bool driven_ = false;
    Queue reads_, awq_, bq_;
    Queue::iterator r_cur_ = reads_.end(), b_cur_ = bq_.end();
    unsigned writes_out_ = 0;
    bool ar_hold_ = false, aw_hold_ = false, w_hold_ = false;
    AHeld ar_held_{}, aw_held_{};
    AxiMasterSignals w_held_{};
    AxiSlaveSignals out_{};
    AxiMemoryStats stats_{};
};

}  // namespace ridgeflow

// Copy the master's outputs of a Verilated model into an AxiMasterSignals.
// P: the port prefix as Verilator spells it (an Amaranth member `axi`: axi___05F).
#define RIDGEFLOW_AXI_SAMPLE(m, top, P, nwords)                                        \
    do {                                                                               \
        (m).arvalid = (top)->P##arvalid; (m).araddr = (top)->P##araddr;                \
        (m).arlen = (top)->P##arlen; (m).arsize = (top)->P##arsize;                    \
        (m).arburst = (top)->P##arburst; (m).arid = (top)->P##arid;                    \
        (m).awvalid = (top)->P##awvalid; (m).awaddr = (top)->P##awaddr;                \
        (m).awlen = (top)->P##awlen; (m).awsize = (top)->P##awsize;                    \
        (m).awburst = (top)->P##awburst; (m).awid = (top)->P##awid;                    \
        (m).wvalid = (top)->P##wvalid; (m).wstrb = (top)->P##wstrb;                    \
        (m).wlast = (top)->P##wlast;                                                   \
        ::ridgeflow::axi_get_wide((m).wdata, (top)->P##wdata, (nwords));               \
        (m).rready = (top)->P##rready; (m).bready = (top)->P##bready;                  \
    } while (0)

// Drive the slave's outputs (an AxiSlaveSignals) into a Verilated model's inputs.
#define RIDGEFLOW_AXI_DRIVE(top, P, s, nwords)                                         \
    do {                                                                               \
        const ::ridgeflow::AxiSlaveSignals& s_ = (s);                                  \
        (top)->P##arready = s_.arready; (top)->P##awready = s_.awready;                \
        (top)->P##wready = s_.wready;                                                  \
        (top)->P##rvalid = s_.rvalid; (top)->P##rid = s_.rid;                          \
        (top)->P##rresp = s_.rresp; (top)->P##rlast = s_.rlast;                        \
        ::ridgeflow::axi_set_wide((top)->P##rdata, s_.rdata, (nwords));                \
        (top)->P##bvalid = s_.bvalid; (top)->P##bid = s_.bid;                          \
        (top)->P##bresp = s_.bresp;                                                    \
    } while (0)

#endif
