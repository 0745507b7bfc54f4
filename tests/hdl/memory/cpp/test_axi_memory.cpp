// Unit test of sim/harness/verilator/axi_memory.h, built and run by
// tests/hdl/memory/test_axi_frame_store.py (test_cpp_axi_memory).
//   test_axi_memory [TRACE]   self-checks, then replay TRACE (recorded from the Python model)
#include <cstdint>
#include <cstdio>
#include <cstring>
#include <fstream>
#include <sstream>
#include <string>

#include "axi_memory.h"

using ridgeflow::AxiMasterSignals;
using ridgeflow::AxiMemory;
using ridgeflow::AxiProtocolError;
using ridgeflow::AxiSlaveSignals;

static int failures = 0;
#define CHECK(cond)                                                                        \
    do {                                                                                   \
        if (!(cond)) {                                                                     \
            std::fprintf(stderr, "%s:%d: CHECK failed: %s\n", __FILE__, __LINE__, #cond);  \
            ++failures;                                                                    \
        }                                                                                  \
    } while (0)

template <unsigned N>
struct FakeWide {  // VlWide's interface: operator[] on 32-bit words
    uint32_t w[N] = {};
    uint32_t& operator[](size_t k) { return w[k]; }
    const uint32_t& operator[](size_t k) const { return w[k]; }
};

struct FakeTop {  // the mangled port names of an Amaranth member `axi`, Verilator's types
    uint8_t axi___05Farvalid = 0, axi___05Farlen = 0, axi___05Farsize = 0, axi___05Farburst = 0,
            axi___05Farid = 0, axi___05Farready = 0;
    uint32_t axi___05Faraddr = 0, axi___05Fawaddr = 0;
    uint8_t axi___05Fawvalid = 0, axi___05Fawlen = 0, axi___05Fawsize = 0, axi___05Fawburst = 0,
            axi___05Fawid = 0, axi___05Fawready = 0;
    uint8_t axi___05Fwvalid = 0, axi___05Fwlast = 0, axi___05Fwready = 0;
    uint32_t axi___05Fwstrb = 0;
    FakeWide<8> axi___05Fwdata, axi___05Frdata;
    uint8_t axi___05Frvalid = 0, axi___05Frid = 0, axi___05Frresp = 0, axi___05Frlast = 0,
            axi___05Frready = 0;
    uint8_t axi___05Fbvalid = 0, axi___05Fbid = 0, axi___05Fbresp = 0, axi___05Fbready = 0;
};

static void test_write_read(unsigned latency) {
    AxiMemory mem(1 << 16, 32, latency, 8);  // 256-bit bus
    mem.fill(0xEE);
    AxiMasterSignals m;
    m.bready = m.rready = true;
    m.awvalid = true; m.awaddr = 0x1000; m.awlen = 2; m.awsize = 5; m.awburst = 1; m.awid = 3;
    unsigned beat = 0;
    uint64_t wlast_cycle = 0;
    while (beat < 3) {  // 3 beats, the middle one with half its bytes enabled
        m.wvalid = true;
        for (unsigned j = 0; j < 8; ++j) m.wdata[j] = 0x01010101u * (beat * 8 + j);
        m.wstrb = beat == 1 ? 0x0000FFFFull : 0xFFFFFFFFull;
        m.wlast = beat == 2;
        const AxiSlaveSignals s = mem.outputs();
        const bool aw_done = m.awvalid && s.awready, w_done = m.wvalid && s.wready;
        if (w_done && m.wlast) wlast_cycle = mem.cycle();
        mem.tick(m);
        if (aw_done) m.awvalid = false;
        if (w_done) ++beat;
    }
    m.wvalid = false;
    for (int k = 0; k < 200 && !mem.outputs().bvalid; ++k) mem.tick(m);
    CHECK(mem.cycle() == wlast_cycle + 1 + latency);
    CHECK(mem.outputs().bid == 3 && mem.outputs().bresp == 0);
    mem.tick(m);
    CHECK(!mem.outputs().bvalid && mem.writes_outstanding() == 0);
    uint8_t got[96];
    mem.read(0x1000, got, 96);
    CHECK(got[0] == 0 && got[31] == 7 && got[32] == 8 && got[47] == 11);
    CHECK(got[48] == 0xEE && got[63] == 0xEE && got[64] == 16 && got[95] == 23);
    m.arvalid = true; m.araddr = 0x1000; m.arlen = 2; m.arsize = 5; m.arburst = 1; m.arid = 5;
    for (int k = 0; k < 10 && !mem.outputs().arready; ++k) mem.tick(m);
    const uint64_t ar_cycle = mem.cycle();
    mem.tick(m);
    m.arvalid = false;
    for (int k = 0; k < 200 && !mem.outputs().rvalid; ++k) mem.tick(m);
    CHECK(mem.cycle() == ar_cycle + 1 + latency);
    for (unsigned b = 0; b < 3; ++b) {
        const AxiSlaveSignals& s = mem.outputs();
        CHECK(s.rvalid && s.rid == 5 && s.rlast == (b == 2));
        CHECK(s.rdata[0] == (b == 1 ? 0x08080808u : 0x01010101u * (b * 8)));
        CHECK(s.rdata[7] == (b == 1 ? 0xEEEEEEEEu : 0x01010101u * (b * 8 + 7)));
        mem.tick(m);
    }
    CHECK(!mem.outputs().rvalid);
    CHECK(mem.stats().ar == 1 && mem.stats().aw == 1 && mem.stats().r_beats == 3 &&
          mem.stats().w_beats == 3);
}

static void test_outstanding_limit() {
    AxiMemory mem(1 << 16, 8, 50, 8);
    AxiMasterSignals m;
    m.arvalid = true; m.arsize = 3; m.arburst = 1; m.arlen = 15;
    unsigned accepted = 0;
    for (int k = 0; k < 20; ++k) {
        m.araddr = 128 * accepted;
        if (mem.outputs().arready) ++accepted;
        mem.tick(m);
    }
    CHECK(accepted == 8 && mem.reads_outstanding() == 8);
}

template <class F>
static bool throws(F f) {
    try {
        f();
    } catch (const AxiProtocolError& e) {
        std::printf("  expected: %s\n", e.what());
        return true;
    }
    return false;
}

static void test_checks() {
    CHECK(throws([] {  // a read burst crossing a 4 KB boundary
        AxiMemory mem(1 << 16, 32);
        AxiMasterSignals m;
        m.arvalid = true; m.araddr = 0x0FC0; m.arlen = 3; m.arsize = 5; m.arburst = 1;
        mem.tick(m);
    }));
    CHECK(throws([] {  // a write burst crossing a 4 KB boundary
        AxiMemory mem(1 << 16, 32);
        AxiMasterSignals m;
        m.awvalid = true; m.awaddr = 0x2F00; m.awlen = 15; m.awsize = 5; m.awburst = 1;
        mem.tick(m);
    }));
    CHECK(!throws([] {  // up to the boundary is fine
        AxiMemory mem(1 << 16, 32);
        AxiMasterSignals m;
        m.arvalid = true; m.araddr = 0x0F80; m.arlen = 3; m.arsize = 5; m.arburst = 1;
        mem.tick(m);
    }));
    CHECK(throws([] {  // WRAP
        AxiMemory mem(1 << 16, 32);
        AxiMasterSignals m;
        m.arvalid = true; m.arlen = 3; m.arsize = 5; m.arburst = 2;
        mem.tick(m);
    }));
    CHECK(throws([] {  // narrow beats
        AxiMemory mem(1 << 16, 32);
        AxiMasterSignals m;
        m.arvalid = true; m.arlen = 3; m.arsize = 2; m.arburst = 1;
        mem.tick(m);
    }));
    CHECK(throws([] {  // WLAST on beat 0 of 4
        AxiMemory mem(1 << 16, 8, 0);
        AxiMasterSignals m;
        m.awvalid = true; m.awlen = 3; m.awsize = 3; m.awburst = 1;
        mem.tick(m);
        m.awvalid = false;
        m.wvalid = true; m.wstrb = 0xFF; m.wlast = true;
        for (int k = 0; k < 4; ++k) mem.tick(m);
    }));
    CHECK(throws([] {  // ARVALID dropped before ARREADY
        AxiMemory mem(1 << 16, 8, 0, 0);
        AxiMasterSignals m;
        m.arvalid = true; m.arlen = 0; m.arsize = 3; m.arburst = 1;
        mem.tick(m);
        m.arvalid = false;
        mem.tick(m);
    }));
    CHECK(throws([] {  // AR payload changed while waiting
        AxiMemory mem(1 << 16, 8, 0, 0);
        AxiMasterSignals m;
        m.arvalid = true; m.arlen = 0; m.arsize = 3; m.arburst = 1;
        mem.tick(m);
        m.araddr = 8;
        mem.tick(m);
    }));
}

static void test_macros() {
    AxiMemory mem(1 << 16, 32, 0);
    FakeTop storage;
    FakeTop* top = &storage;
    AxiMasterSignals m;
    top->axi___05Fawvalid = 1; top->axi___05Fawaddr = 0x40; top->axi___05Fawsize = 5;
    top->axi___05Fawburst = 1;
    top->axi___05Fwvalid = 1; top->axi___05Fwlast = 1; top->axi___05Fwstrb = 0xFFFFFFFF;
    for (unsigned j = 0; j < 8; ++j) top->axi___05Fwdata[j] = 0xA0000000u + j;
    top->axi___05Fbready = 1; top->axi___05Frready = 1;
    bool aw = false, w = false, b = false;
    for (int k = 0; k < 20 && !b; ++k) {
        RIDGEFLOW_AXI_DRIVE(top, axi___05F, mem.outputs(), mem.data_words());
        RIDGEFLOW_AXI_SAMPLE(m, top, axi___05F, mem.data_words());
        const bool aw_now = top->axi___05Fawvalid && top->axi___05Fawready;
        const bool w_now = top->axi___05Fwvalid && top->axi___05Fwready;
        b = top->axi___05Fbvalid;
        mem.tick(m);
        if (aw_now) { aw = true; top->axi___05Fawvalid = 0; }
        if (w_now) { w = true; top->axi___05Fwvalid = 0; }
    }
    CHECK(aw && w && b);
    top->axi___05Farvalid = 1; top->axi___05Faraddr = 0x40; top->axi___05Farsize = 5;
    top->axi___05Farburst = 1; top->axi___05Farid = 2;
    bool r = false;
    for (int k = 0; k < 20 && !r; ++k) {
        RIDGEFLOW_AXI_DRIVE(top, axi___05F, mem.outputs(), mem.data_words());
        RIDGEFLOW_AXI_SAMPLE(m, top, axi___05F, mem.data_words());
        if (top->axi___05Frvalid) {
            r = true;
            CHECK(top->axi___05Frid == 2 && top->axi___05Frlast == 1);
            for (unsigned j = 0; j < 8; ++j) CHECK(top->axi___05Frdata[j] == 0xA0000000u + j);
        }
        const bool ar_now = top->axi___05Farvalid && top->axi___05Farready;
        mem.tick(m);
        if (ar_now) top->axi___05Farvalid = 0;
    }
    CHECK(r);
    uint64_t q = 0;
    uint32_t words[2] = {0x89ABCDEFu, 0x01234567u}, back[2] = {};
    ridgeflow::axi_set_wide(q, words, 2);
    CHECK(q == 0x0123456789ABCDEFull);
    ridgeflow::axi_get_wide(back, q, 2);
    CHECK(back[0] == words[0] && back[1] == words[1]);
}

// Trace: a header line (data_bytes size read_latency write_latency max_outstanding
// max_writes stall reorder seed fill), then per cycle the 18 master and 11 slave signals
// in hex as sampled at that cycle's edge (order: see the recorder in the Python test).
static void hex_words(const std::string& h, uint32_t* out, unsigned nwords) {
    for (unsigned k = 0; k < nwords; ++k) out[k] = 0;
    unsigned bit = 0;
    for (size_t i = h.size(); i-- > 0; bit += 4) {
        const char c = h[i];
        const unsigned v = c <= '9' ? c - '0' : (c | 0x20) - 'a' + 10;
        if (bit / 32 < nwords) out[bit / 32] |= v << (bit % 32);
    }
}

static int replay(const char* path) {
    std::ifstream in(path);
    if (!in) { std::fprintf(stderr, "cannot open %s\n", path); return 1; }
    unsigned db, rl, wl, mo, mw, reorder, fill;
    double stall;
    unsigned long long size, seed;
    in >> db >> size >> rl >> wl >> mo >> mw >> stall >> reorder >> seed >> fill;
    AxiMemory mem(size, db, rl, mo);
    mem.set_write_latency(wl);
    mem.set_max_outstanding_writes(mw);
    mem.set_stall(stall, seed);
    mem.set_reorder(reorder != 0);
    mem.fill(static_cast<uint8_t>(fill));
    const unsigned nw = mem.data_words();
    std::string line;
    std::getline(in, line);
    unsigned long long cycle = 0, bad = 0;
    while (std::getline(in, line)) {
        if (line.empty()) continue;
        std::istringstream ls(line);
        std::string f[29];
        for (auto& x : f) ls >> x;
        auto v = [&](int k) { return std::stoull(f[k], nullptr, 16); };
        AxiMasterSignals m;
        m.arvalid = v(0); m.araddr = v(1); m.arlen = v(2); m.arsize = v(3); m.arburst = v(4);
        m.arid = v(5); m.awvalid = v(6); m.awaddr = v(7); m.awlen = v(8); m.awsize = v(9);
        m.awburst = v(10); m.awid = v(11); m.wvalid = v(12); hex_words(f[13], m.wdata, nw);
        m.wstrb = v(14); m.wlast = v(15); m.rready = v(16); m.bready = v(17);
        const AxiSlaveSignals& s = mem.outputs();
        uint32_t rdata[ridgeflow::kAxiMaxWords];
        hex_words(f[22], rdata, nw);
        bool ok = s.arready == bool(v(18)) && s.awready == bool(v(19)) &&
                  s.wready == bool(v(20)) && s.rvalid == bool(v(21)) && s.bvalid == bool(v(26));
        if (ok && s.rvalid)
            ok = s.rid == v(23) && s.rresp == v(24) && s.rlast == bool(v(25)) &&
                 std::memcmp(s.rdata, rdata, 4 * nw) == 0;
        if (ok && s.bvalid) ok = s.bid == v(27) && s.bresp == v(28);
        if (!ok && bad++ < 5) std::fprintf(stderr, "cycle %llu: outputs differ\n", cycle);
        mem.tick(m);
        ++cycle;
    }
    std::printf("replayed %llu cycles: %llu mismatches, %llu AR, %llu AW\n", cycle, bad,
                (unsigned long long)mem.stats().ar, (unsigned long long)mem.stats().aw);
    return bad == 0 && cycle > 0 ? 0 : 1;
}

int main(int argc, char** argv) {
    test_write_read(0);
    test_write_read(32);
    test_outstanding_limit();
    test_checks();
    test_macros();
    int rc = failures ? 1 : 0;
    if (argc > 1 && replay(argv[1]) != 0) rc = 1;
    std::printf("%s (%d failed checks)\n", rc ? "FAIL" : "PASS", failures);
    return rc;
}
