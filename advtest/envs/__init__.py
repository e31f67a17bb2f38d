"""Gymnasium envs: ``advtest/Parking-v1`` and ``advtest/AdversarialParking-v1``.

Importing this package registers both ids (idempotently, with string entry points). Version 1
is the rigid-body world (cars collide and stop), every adversary driven, and the normalised
action space of ``advtest.spaces``; policies trained on version 0 are refused by the loader.
"""

from __future__ import annotations

import gymnasium as gym

from advtest.spaces import ENV_VERSION

PARKING_ID = f"advtest/Parking-v{ENV_VERSION}"
ADVERSARIAL_ID = f"advtest/AdversarialParking-v{ENV_VERSION}"

__all__ = ["ADVERSARIAL_ID", "ENV_VERSION", "PARKING_ID", "register_envs"]


def register_envs() -> None:
    """Register the advtest env ids once."""
    for env_id, entry in (
        (PARKING_ID, "advtest.envs.parking:ParkingEnv"),
        (ADVERSARIAL_ID, "advtest.agents.defaults:make_adversarial_env"),
    ):
        if env_id not in gym.registry:
            gym.register(id=env_id, entry_point=entry, disable_env_checker=False)


register_envs()
