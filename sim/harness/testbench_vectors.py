"""A short golden stream for the packaged IP's self-checking Verilog test bench.

:func:`testbench_vectors` renders a few frames of a ready-made ground-vehicle scene
(:mod:`ridgeflow.golden.obstacle.scene`, ``straight``: a box on a textured floor,
the camera of :func:`ridgeflow.golden.obstacle.scene.default_camera`) at the core's frame
size, and the outputs the golden models expect for them
(:func:`ridgeflow.sim.harness.expected.sensor_expected_words_of_stream`): flow words
and mask words per pixel of every output frame.  ``ridgeflow package`` writes them as
``$readmemh`` files (:func:`ridgeflow.sim.toolchain.fusesoc_core.write_hex_vectors`).

The bench's frame size need not be the core's: :func:`ridgeflow.sim.toolchain.designs.bench_camera` gives the camera of
the same optics at a smaller frame (the package then generates the bench's own build of
the IP at that size, see :func:`ridgeflow.sim.toolchain.package.package`).
"""

from __future__ import annotations

import numpy as np

from ridgeflow.sim.harness.expected import mask_words, sensor_expected_words_of_stream

__all__ = ["testbench_vectors", "SMALL_BENCH_SIZE"]

#: The default bench's frame size (``ridgeflow package --testbench small``), at most the
#: core's: small enough that Icarus runs the whole sensor through the bench's frames in
#: about a minute.
SMALL_BENCH_SIZE = (32, 24)


def testbench_vectors(cfg, width, height, camera, frames, scene="straight") -> dict:
    """``{"video": [(data, sof, eol)], "flow": [(care, word)], "mask": [word] or None,
    "frames": n, "valid_flow_frames", "valid_mask_frames"}`` for ``frames`` frames:
    every pixel of every output frame; ``care`` 1 = the word must match exactly, 0 = a
    start-up frame, where only ``valid`` (bit 32) must be 0."""
    from ridgeflow.golden.obstacle.scene import render_image, scene_params
    if not isinstance(frames, int) or frames < 1:
        raise ValueError(f"frames must be a positive integer, not {frames!r}")
    params = scene_params(scene, width=width, height=height, frames=max(frames, 2))
    images = [np.asarray(render_image(params, t), np.uint8) for t in range(frames)]
    video = [(int(f[y, x]), int(x == 0 and y == 0), int(x == width - 1))
             for f in images for y in range(height) for x in range(width)]
    items, bad = sensor_expected_words_of_stream(video, width, height, cfg, camera)
    assert not any(bad)
    flow, mask = [], ([] if camera is not None else None)
    for it in items:
        if it["flow"] is None:
            flow += [(0, 0)] * (width * height)
        else:
            flow += [(1, int(w)) for w in np.asarray(it["flow"], np.uint64).ravel()]
        if mask is not None:
            mask += [int(w) for w in mask_words(it["mask"], it["mask_pixel_valid"]).ravel()]
    return {"video": video, "flow": flow, "mask": mask, "frames": frames,
            "valid_flow_frames": sum(it["flow"] is not None for it in items),
            "valid_mask_frames": sum(bool(it.get("mask_valid")) for it in items)}
