"""The solver: tooth, neutral curve and kinematics, envelope, outlines (numpy/scipy only)."""
