"""The reproduction of the paper: its printed numbers beside the computed ones, its figures."""
