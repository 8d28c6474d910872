"""Shared infrastructure of every layer: errors, validation, tolerances, choices, records,
executors.
"""
