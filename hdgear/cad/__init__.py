"""Solids and files: the only package that imports OCP, cadquery or build123d.

Flow: exact profiles (:mod:`.profile`, fitted with :mod:`.fit`, numpy only) →
OCC edges (:mod:`.wires`) → faces and solids assembled with shared edges
(:mod:`.topo`, :mod:`.parts`) → files (:mod:`.export`) and native cadquery /
build123d objects (:mod:`.ecosystems`). Exact reference volumes live in
:mod:`.exact`. Import the submodules you need; this package imports nothing heavy.
"""
