"""The comparison cases of the paper's section 5, as `tools/flexarm compare` and `tools/flexarm
sim --compare` run them: (directory slug, label, controller, switching, avsc, NTSMC as written).

Standard library only (imported for --help).
"""

from __future__ import annotations

# (slug, label, controller, switching, avsc, unregularized NTSMC)
CASES = [
    ("ntsmc-fuzzy-avsc-on", "NTSMC fuzzy + AVSC (paper)", "ntsmc", "fuzzy", "on", False),
    ("ntsmc-fuzzy-avsc-off", "NTSMC fuzzy, AVSC off", "ntsmc", "fuzzy", "off", False),
    ("smc-sat-avsc-on", "SMC sat + AVSC", "smc", "sat", "on", False),
    ("smc-sat-avsc-off", "SMC sat, AVSC off", "smc", "sat", "off", False),
    ("ntsmc-as-written", "NTSMC as written (unregularized)", "ntsmc", "fuzzy", "on", True),
]
