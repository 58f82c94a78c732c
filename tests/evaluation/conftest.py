"""Fixtures shared by the replay tests: the simulated M300's vehicle file and a model fitted
on the synthetic tunnel table."""

import pytest

from tests.evaluation import synth
from windd import synthetic
from windd.config import load_vehicle
from windd.core.model_fit import fit_wind_model


@pytest.fixture(scope="module")
def vehicle():
    return load_vehicle(synth.VEHICLE)


@pytest.fixture(scope="module")
def model(vehicle):
    return fit_wind_model(synthetic.tunnel_table(yaw_step_deg=20.0, noise=0.05), vehicle.name,
                          horizontal_input=vehicle.observer.horizontal_input)
