"""Gymnasium envs: ``advtest/Parking-v0`` and ``advtest/AdversarialParking-v0``.

Importing this package registers both ids (idempotently, with string entry points).
"""

from __future__ import annotations

import gymnasium as gym

PARKING_ID = "advtest/Parking-v0"
ADVERSARIAL_ID = "advtest/AdversarialParking-v0"


def register_envs() -> None:
    """Register the advtest env ids once."""
    for env_id, entry in (
        (PARKING_ID, "advtest.envs.parking:ParkingEnv"),
        (ADVERSARIAL_ID, "advtest.envs.adversarial:AdversarialParkingEnv"),
    ):
        if env_id not in gym.registry:
            gym.register(id=env_id, entry_point=entry, disable_env_checker=False)


register_envs()
