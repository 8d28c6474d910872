"""Plain-text rendering of command results (no computing)."""
