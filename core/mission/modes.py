"""What the human may do in each of the paper's study modes.

==========  ========  ==================  ====================
mode        sketches  answers questions   volunteers statements
==========  ========  ==================  ====================
robot       no        no                  no
active      yes       yes                 no
passive     yes       no (none asked)     yes
both        yes       yes                 yes
==========  ========  ==================  ====================
"""

from __future__ import annotations

from typing import Literal, NamedTuple, cast

from harps.core.errors import SettingError

Mode = Literal["robot", "active", "passive", "both"]


class Permissions(NamedTuple):
    """What a mode lets the human do."""

    sketch: bool
    """Draw sketches (new landmarks in the codebook)."""
    answer: bool
    """Be asked questions (the robot asks only in these modes)."""
    tell: bool
    """Volunteer statements."""


MODES: dict[str, Permissions] = {
    "robot": Permissions(False, False, False),
    "active": Permissions(True, True, False),
    "passive": Permissions(True, False, True),
    "both": Permissions(True, True, True),
}
"""Every mode and what it permits, in the order the command line lists them."""

NOBODY = Permissions(False, False, False)
"""What a mission without a human permits, whatever its mode."""


def as_mode(text: str) -> Mode:
    """``text`` as a mode, or :class:`~harps.core.errors.SettingError` listing the modes."""
    if text not in MODES:
        raise SettingError(f"unknown mode {text!r}: use one of {', '.join(MODES)}")
    return cast(Mode, text)
