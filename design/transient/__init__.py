"""The window through the attack: exact metrics and the joint design of (mu, h)."""
