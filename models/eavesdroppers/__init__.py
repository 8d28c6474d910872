"""Eavesdroppers who know the scheme, decoy tracks, certificates and the attack table."""
