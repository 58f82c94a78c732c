"""tools/offset_ceiling.py: the hindsight constant offset behind the low-wind gain's ceiling."""

import numpy as np
import offset_ceiling as oc


def _flight(n: int = 400, seed: int = 0) -> tuple[np.ndarray, np.ndarray]:
    """True wind (n, 3) and a heading (n,) that turns once (rad)."""
    rng = np.random.default_rng(seed)
    truth = np.c_[rng.normal(2.0, 0.5, (n, 2)), np.zeros(n)]
    return truth, np.linspace(0.0, 2 * np.pi, n)


def _linear_run(truth: np.ndarray, heading: np.ndarray, b_true: np.ndarray,
                slope_n_per_m_s: float = 0.25, noise: np.ndarray | None = None):
    """A wind that an uncorrected body-fixed offset b_true turns into an error
    (b_true − b)/slope, rotated into NED with the heading."""
    c, s = np.cos(heading), np.sin(heading)

    def run(b: np.ndarray) -> np.ndarray:
        d = (b_true - b) / slope_n_per_m_s
        e = np.c_[c * d[0] - s * d[1], s * d[0] + c * d[1], np.zeros(len(c))]
        return truth + e + (0.0 if noise is None else noise)
    return run


def test_recovers_the_offset_of_a_linear_response_and_leaves_only_the_noise() -> None:
    truth, psi = _flight()
    b_true = np.array([0.17, -0.09])
    noise = np.c_[np.random.default_rng(1).normal(0, 0.05, (len(psi), 2)), np.zeros(len(psi))]
    b, wind = oc.hindsight_offset(_linear_run(truth, psi, b_true, noise=noise), truth,
                                  np.ones(len(psi), bool))
    assert np.allclose(b, b_true, atol=0.01)
    err = np.sqrt(np.mean(np.sum((wind[:, :2] - truth[:, :2]) ** 2, axis=1)))
    assert err < 1.05 * np.sqrt(np.mean(np.sum(noise[:, :2] ** 2, axis=1)))


def test_a_mildly_nonlinear_response_converges_in_the_default_steps() -> None:
    truth, psi = _flight()
    b_true = np.array([-0.25, 0.2])
    lin = _linear_run(truth, psi, b_true)

    def run(b: np.ndarray) -> np.ndarray:
        w = lin(b)
        return w + 0.8 * np.sum((b_true - b) ** 2)  # a bias that grows with the miss
    b, _ = oc.hindsight_offset(run, truth, np.ones(len(psi), bool))
    assert np.allclose(b, b_true, atol=0.02)


def test_only_the_masked_ticks_decide_the_offset() -> None:
    truth, psi = _flight()
    a, other = np.array([0.1, 0.1]), np.array([-0.3, 0.2])
    run_a, run_o = _linear_run(truth, psi, a), _linear_run(truth, psi, other)
    mask = np.arange(len(psi)) % 3 == 0

    def run(b: np.ndarray) -> np.ndarray:
        return np.where(mask[:, None], run_a(b), run_o(b))
    b, _ = oc.hindsight_offset(run, truth, mask)
    assert np.allclose(b, a, atol=1e-6)


def test_invalid_ticks_are_left_out_and_no_valid_tick_gives_zero() -> None:
    truth, psi = _flight()
    b_true = np.array([0.05, 0.12])
    lin = _linear_run(truth, psi, b_true)
    bad = np.arange(len(psi)) % 4 == 1

    def run(b: np.ndarray) -> np.ndarray:
        w = lin(b)
        w[bad] = np.nan
        return w
    b, wind = oc.hindsight_offset(run, truth, np.ones(len(psi), bool))
    assert np.allclose(b, b_true, atol=1e-6) and np.isnan(wind[bad]).all()
    b0, _ = oc.hindsight_offset(run, truth, bad)
    assert np.array_equal(b0, np.zeros(2))
