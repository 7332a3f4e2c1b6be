"""Mesh analysis: the assembled state, clearance and backlash, teeth in mesh, the motion
trajectory and the 2D interference check (numpy, scipy and shapely only; no CAD kernel).

:func:`hdgear.analysis.check.run_check` runs all of it, with the manifold3d check of
:mod:`hdgear.mesh` when asked, and returns a :class:`~hdgear.analysis.check.CheckResult`.
"""
