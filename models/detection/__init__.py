"""Quickest change detection on packet arrivals: Shiryaev, its log-odds grid, the hidden-Markov
twin.
"""
