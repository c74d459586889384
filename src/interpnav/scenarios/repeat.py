"""The ``repeat-K`` family: ``K`` people walking the same path one after the other.

The paper's online-learning simulation (Sec. V, Fig. 5) has two people on the same path in
succession; ``repeat-K`` has ``K`` of them, so that what the robot learns from each can be read
as a learning curve (interference events of person ``i`` against ``i``). Person ``i``
(``i = 0 .. K - 1``) walks from ``(4 + 7 i, 4)`` to ``(4 + 7 i, -5)`` m at 1 m/s, starting at
``11.7 i`` s: the path of ``online-learning`` shifted 7 m along the robot's way per person and
11.7 s later, the time the robot takes for 7 m at 0.6 m/s, so at the nominal pace every
person meets the robot as the first one did. The robot drives from the origin to
``(7 K, 0)`` m (``repeat-2`` is ``online-learning``'s geometry) and learns in memory.

``repeat-K`` leaves the band ``-135 <= theta <= -45`` degrees out of the training data, as
``online-learning`` does (every sample of a person walking across the robot's way to its
right: the situation of this path); ``repeat-K-full`` keeps the whole library. The built-in
``repeat-5`` and ``repeat-5-full`` are also TOML files of this package (and Gymnasium ids);
:func:`repeat_mapping` is the one definition both follow.
"""

from __future__ import annotations

import re
from typing import Any, Final

__all__ = ["REPEAT_NAME", "repeat_mapping"]

#: ``repeat-K`` or ``repeat-K-full``, K >= 1.
REPEAT_NAME: Final[re.Pattern[str]] = re.compile(r"repeat-([1-9][0-9]?)(-full)?")
#: Along-track spacing of the people's paths, m, and of their start times, s.
_SPACING_M: Final[float] = 7.0
_SPACING_S: Final[float] = 11.7


def repeat_mapping(k: int, *, full: bool = False) -> dict[str, Any]:
    """The scenario tables of ``repeat-K`` (``full``: ``repeat-K-full``), as a TOML file has them.

    Parameters
    ----------
    k : int
        Number of people, 1 <= k <= 99.
    full : bool
        Keep the whole training library (no excluded band).

    Returns
    -------
    dict
        The ``[scenario]``, ``[world]``, ``[training]`` and ``[[people]]`` tables.
    """
    if not 1 <= k <= 99:
        raise ValueError(f"repeat-K needs 1 <= K <= 99 people, got {k}")
    name = f"repeat-{k}" + ("-full" if full else "")
    band = "the whole library" if full else "the training band of their path removed"
    data: dict[str, Any] = {
        "scenario": {
            "name": name,
            "description": f"{k} people on the same path one after the other; {band}",
            "seed": 2,
            "robot_start": [0.0, 0.0],
            "robot_goal": [_SPACING_M * k, 0.0],
            "robot_initial_speed_mps": 0.6,
            "learning": "memory",
            "time_limit_factor": 2.0,
        },
        "world": {"delta_th_m": 1.5},
        "people": [
            {
                "start": [4.0 + _SPACING_M * i, 4.0],
                "goal": [4.0 + _SPACING_M * i, -5.0],
                "speed_mps": 1.0,
                "start_time_s": round(_SPACING_S * i, 6),
            }
            for i in range(k)
        ],
    }
    if not full:
        data["training"] = {"exclude": [{"attribute": "theta", "low": -135.0, "high": -45.0}]}
    return data
