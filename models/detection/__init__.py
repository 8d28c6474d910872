"""Quickest change detection on packet arrivals: Shiryaev, its log-odds grid, the hidden-Markov
twin; the drift at the attack's true loss rate, and the detectors robust to it (mixture
Shiryaev, GLR) with their product grid (docs/theory.md §12).
"""
