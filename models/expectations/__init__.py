"""Exact expected error covariances: steady state, trajectories, the transient through the
attack.
"""
