"""Geometry kernels: distances, sphere covers, forbidden joint-angle intervals (compiled)."""
