"""Shared fixtures: small factories for the systems the tests build again and again."""

from __future__ import annotations

import numpy as np
import pytest

import tumbler


@pytest.fixture
def make_sim():
    """Factory: a Simulation in a non-rotating drum, gravity off unless asked for."""

    def factory(
        diameter: float = 0.07,
        length: float = 0.025,
        rpm: float = 0.0,
        contact: tumbler.ContactParams | None = None,
        gravity=(0.0, 0.0, 0.0),
        **kwargs,
    ) -> tumbler.Simulation:
        return tumbler.Simulation(
            tumbler.Drum(diameter=diameter, length=length, rpm=rpm),
            contact=contact if contact is not None else tumbler.ContactParams.paper(),
            gravity=gravity,
            **kwargs,
        )

    return factory


@pytest.fixture
def rng() -> np.random.Generator:
    return np.random.default_rng(12345)
