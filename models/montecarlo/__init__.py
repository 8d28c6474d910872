"""Monte Carlo of the whole loop: engine, inner loop, result, statistics, size limits."""
