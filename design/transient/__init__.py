"""The window through the attack: exact metrics, the joint design of (mu, h), the jammer's gain
against its loss rate and the design against the worst jammer (docs/theory.md §12)."""
