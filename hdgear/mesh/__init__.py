"""Meshes and the 3D interference check: the only package that imports manifold3d or trimesh."""
