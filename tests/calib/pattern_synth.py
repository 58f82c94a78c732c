"""Synthetic flights of the calibration pattern: the mission (windd.mission) turned into the
simulator's trajectory (windd.sim.mission), its setpoint velocity and yaw flown through
windd.synthetic's rigid-body inversion with a known drag law, plus sensor noise."""

from __future__ import annotations

import numpy as np

from tests.evaluation.synth import noisy
from windd import synthetic
from windd.core.telemetry import SampleBatch
from windd.mission.items import Home, pattern_items
from windd.mission.pattern import PatternSpec, plan_pattern
from windd.sim.mission import mission_builder

HOME = Home(47.397742, 8.545594, 488.0)
SMALL = PatternSpec(speeds_m_s=(2.0, 4.0, 6.0), vertical_speeds_m_s=(1.0, 2.0),
                    hover_s=10.0)


def pattern_flight(spec: PatternSpec, wind_n: np.ndarray, seed: int = 0
                   ) -> tuple[SampleBatch, np.ndarray]:
    """Samples (50 Hz) of the pattern flown in ``wind_n`` ((3,) or a function of time
    t s → (N, 3)); returns the batch and the wind per sample (N, 3)."""
    traj = mission_builder(pattern_items(plan_pattern(spec), HOME), HOME).build()
    t = np.arange(0.0, traj.duration, synthetic.DT)
    sp = np.array([traj.setpoint(x) for x in t])
    vel, yaw = sp[:, 3:6], sp[:, 9]
    wind = wind_n(t) if callable(wind_n) else np.broadcast_to(np.asarray(wind_n, float),
                                                              (len(t), 3)).copy()
    b, _ = synthetic.flight(vel, yaw, wind)
    return noisy(b, seed), wind
