"""What a solid is to the surface tension (docs/solver.md, "Wetting"): a wall's or a collider's ``wetting`` and
``contact_angle`` [degree], and the contact angle as the core takes it [rad]."""

from __future__ import annotations

import math
from typing import Any

from ..errors import InputError
from .fields import Field

#: What a solid is to the surface tension (docs/solver.md, "Wetting"), and so the angle the sauce meets it at.
WETTINGS = ("air", "neutral", "wet")
WETTING_DOC = ("surface tension only: what the solid is to the sauce's volume fraction: air (the sauce beads, "
               "about 180 degrees), neutral (mirrored, 90 degrees) or wet (sauce: it spreads, towards 0 degrees)")

CONTACT_ANGLE = Field("number", default=None, lo=20, hi=160, unit="degree",
                      doc="surface tension only, with wetting neutral: the angle the sauce's surface meets the solid "
                          "at, through the sauce (90: square; under 90 it spreads, over 90 it beads; absent: the "
                          "mirrored fraction alone)")


def contact_angle(s: dict[str, Any], path: str) -> float:
    """A solid's checked contact_angle [degree] as the core takes it [rad] (NaN: none): only with wetting neutral."""
    theta = s["contact_angle"]
    if theta is None:
        return math.nan
    if s["wetting"] != "neutral":
        raise InputError(f"{path}.contact_angle: applies with wetting \"neutral\" only (air beads and wet spreads, "
                         f"each at its own angle), got {theta:g} degrees with wetting \"{s['wetting']}\"")
    return math.radians(theta)
