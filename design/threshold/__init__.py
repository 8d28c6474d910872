"""The detector threshold h: sampled and exact false-alarm laws, Bayes risk, hidden-Markov;
delays at the attack's true loss rate and the robust detectors' thresholds (§12)."""
