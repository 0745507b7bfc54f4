// Verilator bench of ExternalFrameStores (top "axi_stores") with ridgeflow::AxiMemory,
// built with the stores' exported Verilog by tests/hdl/memory/test_axi_frame_store.py
// (build_verilator_bench).
//   bench W H FRAMES VBLANK_LINES LATENCY DATA_BYTES COUPLE STALL MEM_BYTES
// Pixels are a hash of (frame, index); every output lane of a written frame is checked.
// COUPLE 1: the derivative stream follows the raw output 2 rows + 19 clocks behind (DER).
#include <cstdio>
#include <cstdlib>
#include <vector>
#include "Vaxi_stores.h"
#include "verilated.h"
#include "axi_memory.h"

using namespace ridgeflow;

static uint32_t pix(uint64_t f, uint64_t i, unsigned bits) {
    return static_cast<uint32_t>(splitmix64((f << 32) ^ i ^ (uint64_t(bits) << 60)) &
                                 ((1ull << bits) - 1));
}

int main(int argc, char** argv) {
    if (argc < 10) return 2;
    const unsigned W = atoi(argv[1]), H = atoi(argv[2]), N = atoi(argv[3]), VB = atoi(argv[4]);
    const unsigned LAT = atoi(argv[5]), DB = atoi(argv[6]);
    const int couple = atoi(argv[7]);
    const double stall = atof(argv[8]);
    const unsigned long long mem_bytes = strtoull(argv[9], nullptr, 0);
    const uint64_t NP = uint64_t(W) * H, total = N * NP;
    const long lag = 2 * W + 19;
    Vaxi_stores* top = new Vaxi_stores;
    AxiMemory mem(mem_bytes, DB, LAT, 8);
    mem.set_stall(stall, 1);
    mem.fill_random(7);
    const unsigned nw = mem.data_words();
    AxiMasterSignals m;
    top->width = W; top->height = H; top->clear = 0; top->rst = 1;
    for (int k = 0; k < 4; ++k) { top->clk = 0; top->eval(); top->clk = 1; top->eval(); }
    top->rst = 0; top->clk = 0; top->eval();
    uint64_t raw_sent = 0, der_sent = 0, raw_got = 0, der_got = 0, bad = 0, cycle = 0;
    long raw_blank = 0;
    std::vector<uint64_t> raw_cyc, der_cyc;
    const uint64_t limit = total * 50 + 100000;
    while ((raw_got < total || der_got < total) && cycle < limit) {
        RIDGEFLOW_AXI_DRIVE(top, axi___05F, mem.outputs(), nw);      // 1. slave outputs
        const bool rv = raw_sent < total && raw_blank == 0;
        if (rv) {
            const uint64_t f = raw_sent / NP, i = raw_sent % NP;
            top->raw_i___05Fpayload = pix(f, i, 8) | ((i == 0) << 8) | ((i % W == W - 1) << 9);
        }
        top->raw_i___05Fvalid = rv;
        bool dv = der_sent < total;
        if (couple) {
            const uint64_t eof = (der_sent / NP + 1) * NP;
            dv = dv && raw_got >= (der_sent + lag + 1 < eof ? der_sent + lag + 1 : eof);
        }
        if (dv) {
            const uint64_t f = der_sent / NP, i = der_sent % NP;
            top->der_i___05Fpayload = pix(f, i, 24) | ((i == 0) << 24) | ((i % W == W - 1) << 25);
        }
        top->der_i___05Fvalid = dv;
        const bool rr = !couple || long(raw_got - der_sent) <= lag + 8;
        top->raw_o___05Fready = rr;
        top->der_o___05Fready = 1;
        top->clk = 0; top->eval();                                     // 2. settle
        RIDGEFLOW_AXI_SAMPLE(m, top, axi___05F, nw);                   // 3. master outputs
        const bool raw_in = rv && top->raw_i___05Fready, der_in = dv && top->der_i___05Fready;
        if (top->raw_o___05Fvalid && rr) {
            const uint64_t p = top->raw_o___05Fpayload, f = raw_got / NP, i = raw_got % NP;
            for (unsigned k = 0; k <= 4; ++k) {
                const long src = long(f) - 4 + k;
                if (src >= 0 && ((p >> (8 * k)) & 0xFF) != pix(src, i, 8)) ++bad;
            }
            if (((p >> 40) & 1) != (i == 0)) ++bad;
            raw_cyc.push_back(cycle);
            ++raw_got;
        }
        if (top->der_o___05Fvalid) {
            const auto& w = top->der_o___05Fpayload;
            const unsigned __int128 p = (unsigned __int128)w[0] | ((unsigned __int128)w[1] << 32) |
                                        ((unsigned __int128)w[2] << 64);
            const uint64_t f = der_got / NP, i = der_got % NP;
            for (unsigned k = 0; k <= 2; ++k) {
                const long src = long(f) - 2 + k;
                if (src >= 0 && uint32_t((p >> (24 * k)) & 0xFFFFFF) != pix(src, i, 24)) ++bad;
            }
            der_cyc.push_back(cycle);
            ++der_got;
        }
        top->clk = 1; top->eval();                                     // 4. rising edge
        mem.tick(m);                                                   // 5. handshakes
        if (raw_in) { if (++raw_sent % NP == 0) raw_blank = long(VB) * W; }
        else if (raw_blank > 0) --raw_blank;
        if (der_in) ++der_sent;
        ++cycle;
    }
    double ppc = raw_got == total && der_got == total ? 1e9 : 0.0;
    for (unsigned f = 1; f < N && ppc > 0; ++f) {
        const double a = double(NP) / (raw_cyc[(f + 1) * NP - 1] - raw_cyc[f * NP] + 1);
        const double b = double(NP) / (der_cyc[(f + 1) * NP - 1] - der_cyc[f * NP] + 1);
        ppc = a < ppc ? a : ppc;
        ppc = b < ppc ? b : ppc;
    }
    std::printf("cycles %llu bad %llu ppc %.4f underrun %u write_stall %u axi_error %u\n",
                (unsigned long long)cycle, (unsigned long long)bad, ppc, unsigned(top->underrun),
                unsigned(top->write_stall), unsigned(top->axi_error));
    delete top;
    return 0;
}
