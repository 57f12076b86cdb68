"""Time to upload a CH's data to a hovering UAV (eqs. 9-10), in both readings.

Read literally, eq. 9 rounds each packet up to a whole slot and eq. 10 multiplies
by Q_c: with Table I this is 50,000 slots (5,000 s) per CH, beyond any 140 s
deadline. The default reading ("volume") rounds the whole data volume up once,
ceil(Q_c S_p / (R delta)) slots, about 4.2 s directly above a CH. See
``formulations/physics.md``.
"""

from __future__ import annotations

from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from milp_uav.physics.radio import rate_bps, slant_distance_m
from milp_uav.scenario import Scenario

COLLECTION_MODELS = ("volume", "per-packet")

# Floating-point slack before rounding up, so that an exact multiple of a slot is not
# pushed to the next slot by rounding noise.
_CEIL_SLACK = 1e-9


def _ceil(x: NDArray[np.float64]) -> NDArray[np.float64]:
    # any data at all takes a whole slot, however fast the link (and the slack must not
    # round a tiny positive amount down to none)
    return np.where(x > 0, np.maximum(np.ceil(x - _CEIL_SLACK), 1.0), 0.0)


def slots_per_packet(rate: ArrayLike, packet_bits: float, slot_s: float) -> NDArray[np.float64]:
    """Slots to upload one packet, ceil(S_p / (R delta)) (eq. 9)."""
    return _ceil(packet_bits / (np.asarray(rate, dtype=float) * slot_s))


def collection_slots(
    rate: ArrayLike, packets: Any, packet_bits: float, slot_s: float, model: str = "volume"
) -> NDArray[np.float64]:
    """Slots to upload Q_c packets at rate R (eq. 10), in the chosen reading."""
    r = np.asarray(rate, dtype=float)
    # a rate of 0 (no link) takes forever: infinity, without a warning
    with np.errstate(divide="ignore", over="ignore", invalid="ignore"):
        if model == "volume":
            return _ceil(packets * packet_bits / (r * slot_s))
        if model == "per-packet":
            return packets * slots_per_packet(r, packet_bits, slot_s)
    raise ValueError(f"collection model {model!r} not understood; use one of {COLLECTION_MODELS}")


def collection_time_s(
    horizontal_offset_m: ArrayLike, scenario: Scenario, packets: ArrayLike | None = None
) -> NDArray[np.float64]:
    """Upload time in s of one CH's data to a UAV hovering at a horizontal offset from it.

    The offset is 0 when the UAV hovers directly above the CH at altitude H. ``packets``:
    each CH's own Q_c (the sum of its members' packets), else ``data.packets_per_ch``.
    """
    d = slant_distance_m(horizontal_offset_m, scenario.uav.altitude_m)
    rate = rate_bps(d, scenario.uav.altitude_m, scenario.radio)
    data = scenario.data
    q: Any = data.packets_per_ch if packets is None else np.asarray(packets, dtype=float)
    slots = collection_slots(rate, q, data.packet_bits, data.slot_s, data.collection_time_model)
    return slots * data.slot_s
