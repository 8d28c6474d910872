"""Designs against an eavesdropper who knows the scheme: certified decoys, measured MMSE."""
