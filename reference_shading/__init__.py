"""CPU reference shader: scene -> visibility (Embree) -> G-buffer -> shaded image with exact AOVs."""
