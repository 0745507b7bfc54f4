import pytest

from ridgeflow.sim.harness.stall import StallPattern, splitmix64, uniform


def test_splitmix64_reference_values():
    # Vigna's splitmix64 with state 0 then 0x9E3779B97F4A7C15: first outputs.
    assert splitmix64(0) == 0xE220A8397B1DCDAF
    assert splitmix64(0x9E3779B97F4A7C15) == 0x6E789E6AA1B965F4


def test_pattern_rates_and_reproducibility():
    p = StallPattern(0.3, 0.5, seed=7)
    gaps = [p.gap(c) for c in range(20000)]
    holds = [p.hold(c) for c in range(20000)]
    assert abs(sum(gaps) / 20000 - 0.3) < 0.02
    assert abs(sum(holds) / 20000 - 0.5) < 0.02
    assert gaps == [StallPattern(0.3, 0.5, seed=7).gap(c) for c in range(20000)]
    assert gaps != [StallPattern(0.3, 0.5, seed=8).gap(c) for c in range(20000)]
    assert uniform(7, 0, 5) == StallPattern(0.1, 0.1, 7)._u(0, 5)


def test_zero_probability_never_stalls_and_bad_values_rejected():
    p = StallPattern(0.0, 0.0, seed=1)
    assert not any(p.gap(c) or p.hold(c) for c in range(1000))
    with pytest.raises(ValueError, match=r"input stall probability must be in \[0, 1\), not 1.5"):
        StallPattern(1.5, 0)
