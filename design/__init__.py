"""eavesguard design: optimisation of mu and h, threshold design, studies.

Imports ``models``; never ``reports`` (SPEC section 7).
"""

__all__: list[str] = []
