"""Local Orr--Sommerfeld stability (dynobs.stability) against published values."""

from __future__ import annotations

import numpy as np
import pytest

from dynobs.paper import PAPER, PAPER_BANDS
from dynobs.solver.baseflow import BlasiusSolution, blasius_similarity, local_reynolds
from dynobs.stability import (
    OrrSommerfeld,
    StabilityAnalysis,
    StabilityConfig,
    blasius_operator,
    continue_spatial_mode,
    critical_reynolds,
    grid_boundary_layer,
    make_operator,
    n_factor,
    neutral_frequencies,
    poiseuille_operator,
    refine_spatial_mode,
    run_stability_analysis,
    spatial_eigenvalues,
    temporal_eigenvalues,
    ts_spatial_mode,
)

# Orszag (1971): plane Poiseuille, Re = 10000, alpha = 1.
ORSZAG_C = 0.23752649 + 0.00373967j
# Unstable bands of section 2.2 of [1], inlet units.
PAPER_INLET = PAPER_BANDS["inlet"]
PAPER_OUTLET = PAPER_BANDS["outlet"]
V_G = PAPER["group_velocity"].value


@pytest.fixture(scope="module")
def sol() -> BlasiusSolution:
    return blasius_similarity()


@pytest.fixture(scope="module")
def blasius(sol: BlasiusSolution) -> OrrSommerfeld:
    return blasius_operator(1000.0, n_cheb=80, solution=sol)


@pytest.fixture(scope="module")
def small_run(sol: BlasiusSolution) -> StabilityAnalysis:
    cfg = StabilityConfig(n_stations=3, n_dispersion=9, n_cheb=60)
    return run_stability_analysis(cfg, solution=sol)


def _band(op: OrrSommerfeld, x: float) -> tuple[float, float]:
    """Neutral frequencies at station x, in inlet units."""
    re = float(local_reynolds(x))
    lo, hi = neutral_frequencies(op.with_re(re), 1e-5 * re, 1.6e-4 * re)
    d = re / 1000.0
    return lo.omega / d, hi.omega / d


# --- plane Poiseuille -------------------------------------------------------------------


@pytest.mark.parametrize("n_cheb", [60, 80, 100])
def test_orszag_poiseuille_eigenvalue(n_cheb: int) -> None:
    op = poiseuille_operator(1e4, n_cheb)
    c = temporal_eigenvalues(op, 1.0)[0] / 1.0
    assert abs(c.real - ORSZAG_C.real) < 1e-7
    assert abs(c.imag - ORSZAG_C.imag) < 1e-7


def test_companion_contains_temporal_wavenumber() -> None:
    # omega(alpha = 1) from the temporal problem; the spatial problem at that (complex)
    # omega must return alpha = 1: the quartic linearisation is consistent.
    op = poiseuille_operator(1e4, 60)
    omega = temporal_eigenvalues(op, 1.0)[0]
    alphas = spatial_eigenvalues(op, omega)
    assert np.min(np.abs(alphas - 1.0)) < 1e-8
    mode = refine_spatial_mode(op, omega, 1.0 + 1e-3)
    assert abs(mode.alpha - 1.0) < 1e-8  # limited by the QZ accuracy of omega


def test_generic_profile_callables_match_arrays() -> None:
    grid = grid_boundary_layer(40, 20.0, 2.0)
    a = make_operator(grid, np.tanh, lambda y: -2 * np.tanh(y) / np.cosh(y) ** 2, 500.0)
    b = make_operator(grid, np.tanh(grid.y), -2 * np.tanh(grid.y) / np.cosh(grid.y) ** 2, 500.0)
    np.testing.assert_array_equal(a.u, b.u)
    np.testing.assert_array_equal(a.d2u, b.d2u)
    with pytest.raises(ValueError, match="grid's shape"):
        make_operator(grid, np.ones(3), np.ones(3), 500.0)


# --- Blasius: spatial solver --------------------------------------------------------------


def test_newton_agrees_with_companion_and_dalpha(blasius: OrrSommerfeld) -> None:
    omega = 0.09
    mode = ts_spatial_mode(blasius, omega)
    alphas = spatial_eigenvalues(blasius, omega)
    assert np.min(np.abs(alphas - mode.alpha)) < 1e-8
    assert -mode.alpha.imag > 0.0  # Re = 1000, omega = 0.09 lies inside the unstable band
    h = 1e-5
    plus = continue_spatial_mode(blasius, mode, omega + h)
    minus = continue_spatial_mode(blasius, mode, omega - h)
    fd = (plus.alpha - minus.alpha) / (2 * h)
    assert abs(fd - mode.dalpha_domega) < 1e-6 * abs(mode.dalpha_domega)


@pytest.mark.parametrize("omega", [0.07, 0.09, 0.11])
def test_gaster_relation(blasius: OrrSommerfeld, omega: float) -> None:
    # Gaster (1962): alpha_i ~ -omega_i / v_g for weakly amplified waves, with omega_i the
    # temporal growth at alpha_r and v_g = d omega_r / d alpha the temporal group velocity.
    mode = ts_spatial_mode(blasius, omega)
    ar = mode.alpha.real
    h = 1e-5
    omega_t = temporal_eigenvalues(blasius, ar)[0]
    vg = ((temporal_eigenvalues(blasius, ar + h)[0] - temporal_eigenvalues(blasius, ar - h)[0])
          / (2 * h)).real
    assert omega_t.real == pytest.approx(omega, rel=5e-3)
    assert -omega_t.imag / vg == pytest.approx(mode.alpha.imag, rel=2e-2)


def test_neutral_point_is_temporally_neutral(blasius: OrrSommerfeld) -> None:
    lo, hi = neutral_frequencies(blasius, 0.01, 0.16)
    for mode in (lo, hi):
        assert abs(mode.alpha.imag) < 1e-10
        omega_t = temporal_eigenvalues(blasius, mode.alpha.real)[0]
        assert abs(omega_t - mode.omega) < 1e-7  # dense QZ accuracy of the temporal problem


def test_neutral_frequencies_converge_with_resolution(sol: BlasiusSolution) -> None:
    coarse = blasius_operator(1000.0, n_cheb=50, y_max=60.0, solution=sol)
    fine = blasius_operator(1000.0, n_cheb=110, y_max=100.0, y_half=4.0, solution=sol)
    for a, b in zip(neutral_frequencies(coarse, 0.01, 0.16), neutral_frequencies(fine, 0.01, 0.16)):
        assert a.omega == pytest.approx(b.omega, rel=1e-5)


def test_critical_reynolds(blasius: OrrSommerfeld) -> None:
    crit = critical_reynolds(blasius)
    assert crit.re == pytest.approx(519.1, rel=5e-3)  # accepted 519.23 at alpha ~ 0.303
    assert crit.alpha == pytest.approx(0.303, rel=1e-2)
    assert crit.omega / crit.alpha == pytest.approx(0.397, rel=1e-2)  # phase speed


# --- bands of section 2.2 of [1] ---------------------------------------------------------


def test_inlet_band_matches_paper(blasius: OrrSommerfeld) -> None:
    lo, hi = _band(blasius, 0.0)
    assert lo == pytest.approx(PAPER_INLET[0], rel=0.03)
    assert hi == pytest.approx(PAPER_INLET[1], rel=0.03)


def test_outlet_upper_edge_matches_paper(blasius: OrrSommerfeld) -> None:
    _lo, hi = _band(blasius, 1000.0)
    assert hi == pytest.approx(PAPER_OUTLET[1], rel=0.03)


@pytest.mark.xfail(strict=True, reason=(
    "similarity-profile parallel analysis gives omega_I = 0.01665 at x = 1000 (Re_delta* = 1990), "
    "11% above the 0.015 quoted in section 2.2 of [1]; converged in n_cheb and y_max; the paper's "
    "value would correspond to x ~ 1180 (see the stability report)"))
def test_outlet_lower_edge_matches_paper(blasius: OrrSommerfeld) -> None:
    lo, _hi = _band(blasius, 1000.0)
    assert lo == pytest.approx(PAPER_OUTLET[0], rel=0.03)


# --- N-factor --------------------------------------------------------------------------------


def test_n_factor_is_additive_and_positive_in_band(blasius: OrrSommerfeld) -> None:
    omega = 0.05  # inlet units: unstable from x ~ 0-ish to the middle of the domain
    whole = n_factor(omega, 100.0, 600.0, op=blasius)
    parts = n_factor(omega, 100.0, 300.0, op=blasius) + n_factor(omega, 300.0, 600.0, op=blasius)
    assert whole == pytest.approx(parts, rel=1e-7)
    assert whole > 0.0


def test_n_factor_derivative_is_local_growth(blasius: OrrSommerfeld) -> None:
    omega, x, h = 0.05, 400.0, 5.0
    slope = (n_factor(omega, 0.0, x + h, op=blasius) - n_factor(omega, 0.0, x - h, op=blasius)) / (2 * h)
    re = float(local_reynolds(x))
    d = re / 1000.0
    mode = ts_spatial_mode(blasius.with_re(re), omega * d)
    assert slope == pytest.approx(-mode.alpha.imag / d, rel=1e-3)


# --- driver and figures -------------------------------------------------------------------------


def test_run_stability_analysis_small(small_run: StabilityAnalysis) -> None:
    r = small_run
    assert r.x.shape == r.omega_lo_curve.shape == r.omega_hi_curve.shape == (3,)
    assert np.all(np.diff(r.omega_lo_curve) < 0) and np.all(np.diff(r.omega_hi_curve) < 0)
    assert r.omega_lo_inlet == pytest.approx(PAPER_INLET[0], rel=0.03)
    assert r.omega_hi_outlet == pytest.approx(PAPER_OUTLET[1], rel=0.03)
    assert len(r.dispersion) == 3
    # [1]: v_g ~ 0.375 U_inf (real-axis approximation)
    assert r.group_velocity == pytest.approx(V_G, rel=0.05)
    assert r.group_velocity_band_mean == pytest.approx(V_G, rel=0.05)
    mid = r.dispersion[1]
    inside = (mid.omega > r.omega_lo_curve[1]) & (mid.omega < r.omega_hi_curve[1])
    assert np.all(-mid.alpha.imag[inside] > 0.0)


def test_figures(small_run: StabilityAnalysis, tmp_path) -> None:
    from dynobs.tracking.figures.stability import plot_dispersion, plot_neutral_curve

    fig2 = plot_neutral_curve(small_run)
    fig3 = plot_dispersion(small_run)
    assert len(fig3.axes) == 2
    fig2.savefig(tmp_path / "fig2.png")
    fig3.savefig(tmp_path / "fig3.png")
    assert (tmp_path / "fig2.png").stat().st_size > 0


@pytest.mark.parametrize(
    ("change", "key"),
    [({"n_stations": 1}, "n_stations"), ({"f_scan": (2e-4, 1e-5)}, "f_scan"),
     ({"y_half": 40.0}, "y_half"), ({"dispersion_x": (0.0, 2000.0)}, "dispersion_x"),
     ({"n_cheb": 4}, "n_cheb"), ({"re_inlet": -1.0}, "re_inlet")],
)
def test_config_validation(change: dict, key: str) -> None:
    with pytest.raises(ValueError, match=key):
        StabilityConfig(**change).validate()
