"""drainage fit can fit a viscoelastic coating's retardation time (Kelvin-Voigt)."""

from __future__ import annotations

import dataclasses as dc

import numpy as np
import pytest

from drainage_model import Scenario, simulate
from drainage_model.science.fitting import FIT_PARAMETERS, MeasuredCurve, fit_curves


def test_fit_recovers_a_kelvin_voigt_retardation_time():
    b = Scenario()
    truth = dc.replace(b, coating=dc.replace(b.coating, rheology="kelvin_voigt",
                                             retardation_time=10.0),
                       protocol=dc.replace(b.protocol, profile_times=()))
    r = simulate(truth, error_estimate=False)
    rng = np.random.default_rng(1)
    curve = MeasuredCurve(r.time, r.central_gap + rng.normal(0.0, 0.5e-9, r.time.size))
    start = dc.replace(truth, coating=dc.replace(truth.coating, retardation_time=3.0))
    res = fit_curves([curve], [start], ["retardation_time"], scan=False)
    # 0.5 nm noise on 241 points: measured 10.04 +- 0.03 s (the fit's own grid of 120 nodes
    # against the data's automatic grid adds a bias of the same size)
    assert res.values[0] == pytest.approx(10.0, abs=4 * res.stderr[0] + 0.05)
    assert FIT_PARAMETERS["retardation_time"].dotted == "coating.retardation_time"
