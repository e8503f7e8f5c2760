"""Settings of the correction layer: the cap and CoM blend of every correction, and the final
settle steps of the drift-aware scheme.

The strategies that use them are in :mod:`walking.control.scheme` (the paper's scheme and the
drift-aware one); the settle is in :mod:`walking.correction.settle`.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from sotnav.core.validation import check_fields, check_number
from walking.errors import ParameterError

#: How the CoM follows a correction: the paper's cubic Δ on the CoM ("cubic"), or the
#: preview-control response of the CoM to the corrected ZMP reference ("lipm").
COM_MODES = ("cubic", "lipm")


@dataclass(frozen=True)
class CorrectionParameters:
    """Cap and CoM blend of every correction.

    Attributes:
        cap_x_m: Largest correction along the left ankle's x per correction [m] (paper: 0.02).
        cap_y_m: Largest correction along the left ankle's y per correction [m] (paper: 0.02).
        cap_yaw_rad: Largest heading correction per correction [rad] (paper config: 0.05).
        com_mode: One of :data:`COM_MODES`.
    """

    cap_x_m: float = 0.02
    cap_y_m: float = 0.02
    cap_yaw_rad: float = 0.05
    com_mode: str = "cubic"

    def __post_init__(self) -> None:
        check_fields(self, ("cap_x_m", "cap_y_m", "cap_yaw_rad"), low=0.0, error=ParameterError)
        if self.com_mode not in COM_MODES:
            raise ParameterError(
                f"CorrectionParameters.com_mode={self.com_mode!r} is unknown; valid: {COM_MODES}"
            )

    @property
    def cap_xyyaw(self) -> np.ndarray:
        """(3,) per-axis caps (x [m], y [m], yaw [rad])."""
        return np.array([self.cap_x_m, self.cap_y_m, self.cap_yaw_rad])


@dataclass(frozen=True)
class SettleParameters:
    """The corrective steps in place after the last planned step (drift-aware scheme).

    Each pair of steps lands with two fresh random slips that only a later estimate can see, so
    more and finer pairs help only while estimates keep coming (``bench/closed_loop.py`` and
    ``bench/faults.py`` compare settings).

    The defaults were chosen on the paper's demo with vision on drift seeds 100–111, never on
    the scored seeds 0–19: the tolerance sits below the 1 cm goal by the controller's belief
    error at the feet (a few millimetres), and up to four pairs give more tries when a pair's
    own landings slip a foot out of it again (1 cm and two pairs: final error 0.47–0.83 cm on
    seeds 100–109; 0.7 cm and four pairs: 0.11–0.60 cm on seeds 100–107, the lower maximum).

    Attributes:
        tolerance_m: A foot farther than this from its planned final pose (x-y) after the last
            step is stepped again [m] (> 0).
        max_steps: Most corrective pairs of steps after the walk (0: no settle).
        min_zmp_margin_m: A corrective step is walked only if the ZMP of its pattern stays this
            far inside the support polygon [m] (>= 0).
    """

    tolerance_m: float = 0.007
    max_steps: int = 4
    min_zmp_margin_m: float = 0.01

    def __post_init__(self) -> None:
        check_number(
            self.tolerance_m,
            "SettleParameters.tolerance_m",
            low=0.0,
            low_open=True,
            unit="m",
            error=ParameterError,
        )
        check_number(
            self.max_steps, "SettleParameters.max_steps", low=0, integer=True, error=ParameterError
        )
        check_number(
            self.min_zmp_margin_m,
            "SettleParameters.min_zmp_margin_m",
            low=0.0,
            unit="m",
            error=ParameterError,
        )
