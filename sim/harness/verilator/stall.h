// Seeded per-cycle stall pattern: the C++ twin of sim/harness/stall.py (bit-exact).
//
// At clock cycle c (counted from 0 at the first cycle after reset), for seed N
// and probability P:
//   the source inserts a gap   when uniform(N, SOURCE, c) < P_in,
//   the sink holds ready low   when uniform(N, SINK,   c) < P_out,
// where uniform(seed, stream, c) = splitmix64(splitmix64(seed) ^ (stream << 56) ^ c)
// taken as a 53-bit fraction in [0, 1): (x >> 11) / 2^53.  Both sides of the
// comparison are IEEE doubles, exactly as in Python.
#ifndef RIDGEFLOW_STALL_H
#define RIDGEFLOW_STALL_H

#include <cstdint>

namespace ridgeflow {

enum : uint64_t { STALL_SOURCE = 0, STALL_SINK = 1 };

// Vigna's splitmix64 finaliser (the increment is part of it, as in stall.py).
static inline uint64_t splitmix64(uint64_t x) {
    x += 0x9E3779B97F4A7C15ULL;
    x = (x ^ (x >> 30)) * 0xBF58476D1CE4E5B9ULL;
    x = (x ^ (x >> 27)) * 0x94D049BB133111EBULL;
    return x ^ (x >> 31);
}

static inline double stall_uniform(uint64_t seed, uint64_t stream, uint64_t cycle) {
    uint64_t x = splitmix64(splitmix64(seed) ^ ((stream & 0xFF) << 56) ^ cycle);
    return static_cast<double>(x >> 11) / 9007199254740992.0;  // 2^53
}

class StallPattern {
public:
    StallPattern(double p_in, double p_out, uint64_t seed)
        : p_in_(p_in), p_out_(p_out), s_(splitmix64(seed)) {}

    // The source's decision at cycle c: hold valid low although a pixel waits.
    bool gap(uint64_t c) const { return p_in_ > 0.0 && u(STALL_SOURCE, c) < p_in_; }
    // The sink's decision at cycle c: hold ready low.
    bool hold(uint64_t c) const { return p_out_ > 0.0 && u(STALL_SINK, c) < p_out_; }

private:
    double u(uint64_t stream, uint64_t c) const {
        uint64_t x = splitmix64(s_ ^ (stream << 56) ^ c);
        return static_cast<double>(x >> 11) / 9007199254740992.0;
    }
    double p_in_, p_out_;
    uint64_t s_;
};

}  // namespace ridgeflow

#endif
