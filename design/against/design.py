"""Designs against an eavesdropper who knows the scheme (docs/theory.md §5.4, §5.5).

Three guarantees, and every result says which it carries:

* ``"naive"``: the paper's eavesdropper (the design of :mod:`eavesguard.design.mu.design`);
* ``"certified"``: decoy tracks, the integer ``K`` on the labelled floor
  ``L_lab`` (a floor for **every** eavesdropper without the key), under the user
  budget and an optional bound on the eavesdropper's share of the user's gain;
  analytic, exact over ``K`` (:mod:`.certified`);
* ``"mmse"``: the encoding (``decoy:K`` from the certified optimum outward, or
  ``matched`` noise at some ``mu``) maximising the measured objective of the
  exact MMSE eavesdropper under the budget and the target
  ``J_e* >= (1 - eaves_epsilon) tr P_OP``, by Monte Carlo on common random
  numbers; a measured guarantee with confidence intervals, for that
  eavesdropper only (:mod:`.mmse`).
"""

from __future__ import annotations

from .certified import CERTIFIED_OBJECTIVES, MAX_DECOYS, design_certified
from .mmse import MMSE_BURN_IN, MMSE_PATHS, MMSE_STEPS, design_mmse
from .results import CERTIFICATE, GUARANTEE, AgainstDesign

__all__ = ["AgainstDesign", "design_certified", "design_mmse", "GUARANTEE", "CERTIFICATE",
           "MAX_DECOYS", "CERTIFIED_OBJECTIVES", "MMSE_PATHS", "MMSE_STEPS", "MMSE_BURN_IN"]
