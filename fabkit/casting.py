"""Casting limits the design rules and the mold checks share.

A design's rules (``fabkit.actuators``) refuse what its molds could not cast, and the molds'
checks (``fabkit.molds.verify``) test the same limit on the generated solids; both read it here,
so neither side can drift from the other.
"""

from __future__ import annotations

__all__ = ["MIN_POUR_OPENING_MM"]

#: The narrowest opening a pour is made through (mm): a 1 mm stream, the tip of the syringe the
#: wax is injected with (Process 3.3 step 4) or a thin stream of silicone. Our choice.
MIN_POUR_OPENING_MM = 1.0
