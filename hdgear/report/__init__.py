"""Figures and the report of a design's mesh (matplotlib, Agg renderer)."""
