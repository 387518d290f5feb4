"""JAX float64 against the independent NumPy reference (scripts/numpy_reference.py).

Same trajectories (straight line, curved, curved and banked), every option of the noise model and
of the dose-response, and a small random CSV population read through the Hydra config:
SEL and L_max within 1e-6 dB, awakenings within 1e-9 relative, node histories within 1e-9.
"""

from __future__ import annotations

import copy

import jax.numpy as jnp
import numpy as np
import pytest

from jaxarrival.evaluate import as_observers, evaluate_trajectory, make_trajectory_evaluator
from jaxarrival.populations import load_population

NODES = 101
ORDER = 6
NAMES = ("straight", "curved", "feasible")

# (Hydra overrides, numpy_reference noise file, dose-response, scaled distance)
CASES = {
    "doc29-dp-fican": ((), "doc29", "fican1997", "dp"),
    "simple-dp-fican": (("noise=simple",), "simple", "fican1997", "dp"),
    "doc29-doc29-fican": (("noise.scaled_distance=doc29",), "doc29", "fican1997", "doc29"),
    "simple-doc29-ansi": (("noise=simple", "noise.scaled_distance=doc29",
                           "dose_response=ansi2008"), "simple", "ansi2008", "doc29"),
    "doc29-dp-ansi": (("dose_response=ansi2008",), "doc29", "ansi2008", "dp"),
}
HISTORIES = ("t_s", "x_m", "y_m", "h_m", "v_i_ms", "v_t_ms", "gamma_rad", "chi_rad", "alpha_deg",
             "mu_rad", "thrust_n", "cl", "cd")


def reference_config(nr, conf_dir, noise, dose, scaled):
    cfg = copy.deepcopy(nr.load_config(str(conf_dir), noise=noise, dose_response=dose))
    cfg["noise"]["scaled_distance"] = scaled
    return cfg


@pytest.fixture(scope="module")
def observers(few_observers, feasible_cp):
    """47 map observers plus 16 close to the banked path's ground track (where the lateral
    attenuation and the bank matter most), (N, 3)."""
    from jaxarrival.model.bernstein import basis_matrices

    _, value, first, _ = basis_matrices(ORDER, 9)
    r, r1 = feasible_cp @ value.T, feasible_cp @ first.T
    normal = np.stack([-r1[1], r1[0]]) / np.hypot(r1[0], r1[1])
    near = [r[:2, k] + off * normal[:, k] for k in range(1, 9, 2) for off in (-900.0, -250.0, 300.0, 1200.0)]
    near = np.concatenate([np.asarray(near), np.full((len(near), 1), 2500.0)], axis=1)
    return np.concatenate([few_observers, near])


def compare(report, ref, tol_db=1e-6, tol_rel=1e-9):
    assert np.isfinite(report.awakenings) and report.awakenings > 0
    np.testing.assert_allclose(report.sel_db, ref["sel_db"], rtol=0, atol=tol_db)
    np.testing.assert_allclose(report.lamax_db, ref["lamax_db"], rtol=0, atol=tol_db)
    assert report.awakenings == pytest.approx(ref["awakenings"], rel=tol_rel)
    assert report.flight_time_s == pytest.approx(ref["flight_time_s"], rel=1e-12)
    assert report.max_violation == pytest.approx(ref["max_violation"], rel=1e-9, abs=1e-12)
    assert report.feasible == ref["feasible"]
    for key in HISTORIES:
        got, want = getattr(report.states, key), ref[key]
        np.testing.assert_allclose(got, want, rtol=1e-9,
                                   atol=1e-9 * max(np.abs(want).max(), 1.0), err_msg=key)
    np.testing.assert_array_equal(report.states.configuration, ref["configuration"])
    for kind in ("alpha", "thrust", "bank", "gamma"):
        np.testing.assert_allclose(getattr(report.violations, kind), ref[f"violation_{kind}"],
                                   rtol=1e-9, atol=1e-12, err_msg=kind)


@pytest.mark.parametrize("case", list(CASES))
def test_jax_float64_matches_numpy_reference(nr, conf_dir, model_for, trajectories, observers,
                                             case):
    overrides, noise, dose, scaled = CASES[case]
    _, model = model_for(*overrides)
    assert model.noise_options.model == noise and model.noise_options.scaled_distance == scaled
    assert model.cost_options.dose_response == dose
    cfg = reference_config(nr, conf_dir, noise, dose, scaled)
    obs = as_observers(observers, jnp.float64)
    run = make_trajectory_evaluator(ORDER, NODES, obs, model, dtype=jnp.float64)
    sels = []
    for name in NAMES:
        cp = trajectories[name]
        report = evaluate_trajectory(cp, obs, model, nodes=NODES, evaluator=run)
        compare(report, nr.evaluate(cp, observers, cfg, nodes=NODES))
        sels.append(report.sel_db)
    assert report.feasible  # the last one, the banked path
    assert np.abs(sels[0] - sels[2]).max() > 1.0  # the trajectories do differ


def test_random_csv_population_matches_numpy_reference(nr, conf_dir, compose, trajectories,
                                                       tmp_path_factory):
    from jaxarrival.model import build_model

    rng = np.random.default_rng(2024)
    n = 40
    xs, ys = rng.uniform(-80000.0, 10000.0, n), rng.uniform(-30000.0, 30000.0, n)
    res = rng.integers(0, 9000, n).astype(float)
    xs[:4], ys[:4] = [-80000.0, 10000.0, -80000.0, 10000.0], [-30000.0, 30000.0, 30000.0, -30000.0]
    path = tmp_path_factory.mktemp("csv") / "observers.csv"
    path.write_text("x_m,y_m,residents\n" + "".join(
        f"{float(x)!r},{float(y)!r},{float(r)!r}\n" for x, y, r in zip(xs, ys, res)))
    tc = compose("population=file", f"population.path={path}")
    pop = load_population(tc.population)
    assert pop.x_m.shape == (n,) and pop.residents.sum() == res.sum()
    model = build_model(tc)
    observers = np.stack([pop.x_m, pop.y_m, pop.residents], axis=1)
    np.testing.assert_array_equal(observers, np.stack([xs, ys, res], axis=1))
    cfg = reference_config(nr, conf_dir, "doc29", "fican1997", "dp")
    run = make_trajectory_evaluator(ORDER, NODES, as_observers(pop, jnp.float64), model,
                                    dtype=jnp.float64)
    for name in NAMES:
        cp = trajectories[name]
        report = evaluate_trajectory(cp, pop, model, nodes=NODES, evaluator=run)
        compare(report, nr.evaluate(cp, observers, cfg, nodes=NODES))
