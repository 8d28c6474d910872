"""The system the engineer specifies: plant, Kalman filter, channels, encoding, keyed
indicator, spec files.
"""
