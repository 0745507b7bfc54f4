"""The simulated hardware as a flow source (``--model hdl``).

Runs the ``flow`` stage top on the whole sequence with the chosen backend
and yields, like the golden models, ``(index of the frame the flow belongs
to, flow px, valid)`` for every output whose window is full.  The outputs are
also checked against the integer golden model; a mismatch is an error, since
hardware that disagrees with its contract must not be scored as if it were
right.  ``guard`` (a :class:`ridgeflow.sim.range_guard.RangeGuard`) observes the
``clamped`` bit of every output word.
"""

from __future__ import annotations

from ridgeflow.hdl.flow.stage_tops import output_centre_offset, startup_frames

from ridgeflow.sim.errors import InputError
from ridgeflow.sim.harness.expected import decode_clamped, decode_flow
from ridgeflow.sim.harness.stage_run import run_stage

__all__ = ["flow_fields"]


def flow_fields(frames, config, backend="pysim", stall=0.0, seed=0, vblank=10, guard=None,
                **options):
    result, got = run_stage("flow", list(frames), config, backend, stall, seed, vblank,
                            **options)
    if result["mismatches"]:
        raise InputError(f"the {backend} simulation disagrees with the golden model in "
                       f"{result['mismatches']} pixels (first: {result['first_mismatches'][:1]})")
    off = output_centre_offset("flow", config)
    for n in sorted(got):
        if n >= startup_frames("flow", config):
            flow, valid = decode_flow(got[n], config)
            if guard is not None:
                guard.observe(decode_clamped(got[n], config))
            yield n - off, flow, valid
