"""Reference model of the input guard (:class:`ridgeflow.hdl.sensor.frame_guard.FrameGuard`).

Input: a pixel stream as ``(data, sof, eol)`` tuples, possibly malformed;
output: the complete frames the guard emits (lists of rows) and, per frame,
whether it is bad.  The rules are those of the hardware module's docstring:
pixels before a ``sof`` are dropped (the next frame is bad), short lines are
padded with 0, long lines are cut at ``width`` and the rest dropped up to its
``eol``, a ``sof`` inside a frame pads the rest of that frame; all of these
mark the frame bad.  A frame still incomplete when the input ends is not
returned.
"""

from __future__ import annotations

__all__ = ["guard_frames"]


def guard_frames(pixels, width, height):
    """(frames, bad): the guard's complete output frames and their bad flags."""
    frames, bad = [], []
    state, pending = "SEEK", False
    cur, row = None, []
    i = 0

    def emit(d):
        nonlocal row
        row.append(d)
        if len(row) == width:
            cur.append(row)
            row = []

    def complete():
        return len(cur) == height

    def pad_row():
        while row:
            emit(0)

    def pad_frame():
        while not complete():
            emit(0)

    while i < len(pixels):
        d, sof, eol = pixels[i]
        if state == "SEEK":
            if sof:
                cur, row = [], []
                frames.append(cur)
                bad.append(pending)
                pending = False
                state = "FRAME"
            else:
                pending = True
                i += 1
            continue
        if state == "FRAME":
            if sof and (cur or row):
                bad[-1] = True
                pad_frame()
                state = "SEEK"
                continue
            last_col = len(row) == width - 1
            emit(d)
            i += 1
            if eol and not last_col:
                bad[-1] = True
                pad_row()
                if complete():
                    state = "SEEK"
            elif not eol and last_col:
                bad[-1] = True
                state = "DROP"
            elif complete():
                state = "SEEK"
            continue
        # DROP: the rest of a long line
        if sof:
            if not complete():
                bad[-1] = True
                pad_frame()
            state = "SEEK"
            continue
        i += 1
        if eol:
            state = "SEEK" if complete() else "FRAME"
    if frames and not complete():
        frames.pop()
        bad.pop()
    return frames, bad
