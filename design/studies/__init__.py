"""Robustness studies: grids of channel qualities, burst-length sweeps."""
