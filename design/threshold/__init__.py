"""The detector threshold h: sampled and exact false-alarm laws, Bayes risk, hidden-Markov."""
