"""Dose-response curves and awakenings by hand (docs/model.md section 9)."""

from __future__ import annotations

import math

import jax.numpy as jnp
import numpy as np
import pytest

from jaxarrival.model.cost import (
    CostOptions, DoseResponse, DoseResponseKind, awakenings, percent_awakened,
)


def test_fican1997_by_hand():
    dose = DoseResponse()
    sel_in = jnp.asarray([-10.0, 25.0, 30.0, 30.5, 40.0, 60.0, 280.0, 1e6])
    got = np.asarray(percent_awakened(sel_in, dose, "fican1997"))
    expected = [0.0, 0.0, 0.0, 0.0087 * 0.5**1.79, 0.0087 * 10**1.79, 0.0087 * 30**1.79,
                min(0.0087 * 250**1.79, 100.0), 100.0]
    np.testing.assert_allclose(got, expected, rtol=1e-12, atol=0)
    assert expected[-2] == 100.0  # 250 dB over the threshold is past the cap


def test_ansi2008_by_hand():
    sel_in = np.array([0.0, 40.0, 155.0, 300.0])
    got = np.asarray(percent_awakened(jnp.asarray(sel_in), DoseResponse(), "ansi2008"))
    expected = [100.0 / (1.0 + math.exp(6.8884 - 0.04444 * s)) for s in sel_in]
    np.testing.assert_allclose(got, expected, rtol=1e-12)
    assert 0.0 < got[0] < got[1] < got[2] < got[3] <= 100.0


def test_awakenings_sum_with_indoor_reduction():
    sel = jnp.asarray([[50.5, 60.5, 70.5], [40.0, 90.0, 20.0]])  # outdoor
    residents = jnp.asarray([1000.0, 3000.0, 6000.0])
    got = np.asarray(awakenings(sel, residents, DoseResponse(), CostOptions("fican1997", 20.5)))
    p = lambda s: 0.0087 * max(s - 20.5 - 30.0, 0.0) ** 1.79  # noqa: E731
    want = [sum(r * p(s) / 100 for r, s in zip([1000, 3000, 6000], row))
            for row in ([50.5, 60.5, 70.5], [40.0, 90.0, 20.0])]
    np.testing.assert_allclose(got, want, rtol=1e-12)
    # a different indoor reduction shifts the curve
    less = float(awakenings(sel[0], residents, DoseResponse(), CostOptions("fican1997", 10.5)))
    assert less > got[0]


def test_configured_dose_response_reaches_the_model(model_for):
    _, model = model_for("dose_response=ansi2008")
    assert model.cost_options.dose_response == "ansi2008"
    assert model.cost_options.indoor_reduction_db == 20.5
    assert float(model.dose.ansi_intercept) == -6.8884 and float(model.dose.ansi_slope_per_db) == 0.04444
    _, fican = model_for()
    assert fican.dose == DoseResponse()


def test_unknown_dose_response_raises():
    with pytest.raises(ValueError, match="dose_response.kind"):
        percent_awakened(jnp.asarray([50.0]), DoseResponse(), "schultz")


def test_cost_options_resolve_the_kind_once():
    opts = CostOptions("ansi2008", 20.5)
    assert opts.dose_response is DoseResponseKind.ANSI2008 and opts.dose_response == "ansi2008"
    assert opts == CostOptions(DoseResponseKind.ANSI2008, 20.5)
    with pytest.raises(ValueError, match="dose_response.kind: unknown dose-response 'schultz'"):
        CostOptions("schultz")
