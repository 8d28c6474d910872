"""Linear algebra: Lyapunov solutions and fast traces, Chebyshev interpolation."""
