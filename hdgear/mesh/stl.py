"""Binary STL as written: float32 corners, and the triangles that float32 collapses.

A binary STL stores each corner as three float32 numbers. Near a radius of 90 mm
float32 resolves 7.6 nm (2⁻¹⁷ mm), so two distinct B-rep vertices closer than that round
to one point. Seed 5086 of the sweep (m = 0.64, 280 teeth) has a 5 nm piece in
every circular-spline tooth space, where the flexspline tip's path meets the root
line. On 40 of its 280 spaces both ends of that piece rounded to the same float32
point. The 160 triangles on those pieces (the flank strip's and the end faces') then
had no area, and the edges beside them were shared by four or six triangles: the STL
was not watertight. The triangulation
itself (float64) is closed.

:func:`drop_collapsed` removes a triangle whose corners are not three distinct
float32 points. That is an edge collapse at the file's own precision: the surface
loses no area, and on seed 5086 the triangles left are closed again. An edge collapse
need not always leave a closed mesh, so a caller re-reads a file that lost triangles
(:func:`hdgear.mesh.formats.read_stl` refuses an open one). Files in which nothing
collapses come back byte for byte as they were.
"""

from __future__ import annotations

import numpy as np

__all__ = ["drop_collapsed"]

_HEADER = 80
_RECORD = np.dtype([("normal", "<f4", (3,)), ("corners", "<f4", (3, 3)), ("attr", "<u2")])


def drop_collapsed(data: bytes) -> tuple[bytes, int]:
    """(binary STL ``data`` less the triangles whose corners coincide in float32, the number dropped).

    ``data`` is returned unchanged (the same object) when no triangle is collapsed.

    Raises
    ------
    ValueError
        ``data`` is not a binary STL (its length disagrees with its triangle count).
    """
    if len(data) < _HEADER + 4:
        raise ValueError(f"a binary STL has at least {_HEADER + 4} bytes; this one has {len(data)}")
    count = int(np.frombuffer(data, "<u4", 1, _HEADER)[0])
    if len(data) != _HEADER + 4 + count * _RECORD.itemsize:
        raise ValueError(f"a binary STL of {count} triangles has {_HEADER + 4 + count * _RECORD.itemsize} "
                         f"bytes; this one has {len(data)}")
    rec = np.frombuffer(data, _RECORD, count, _HEADER + 4)
    c = rec["corners"]
    collapsed = ((c[:, 0] == c[:, 1]).all(1) | (c[:, 1] == c[:, 2]).all(1) | (c[:, 2] == c[:, 0]).all(1))
    dropped = int(collapsed.sum())
    if not dropped:
        return data, 0
    kept = rec[~collapsed]
    return data[:_HEADER] + np.uint32(len(kept)).astype("<u4").tobytes() + kept.tobytes(), dropped
