"""The empirical curves (Eqs. 11-13) and their fits, on synthetic data at the paper's levels."""
import numpy as np
import pytest

from dem.study import fits

# Each equation written out as printed, independently of dem.study.fits, with hump-shaped
# coefficients (peak inside the sweep, 40-70 %/s) and the sweep levels of Table 1.
CASES = {
    "frequency": (lambda x, a, b, c, d, p: (a + b * x + c * x**2 + d * x**3) * np.exp(-p * x),
                  dict(a=-390.0, b=52.0, c=-1.5, d=0.017, p=0.05), np.arange(15.0, 40.1, 5.0)),
    "amplitude": (lambda x, a, b, c: a / x**3 * np.exp(-b / x**3) + c,
                  dict(a=800.0, b=8.0, c=30.0), np.arange(1.5, 4.51, 0.5)),
    "angle": (lambda x, a, b, c: (a + b / x**2) * np.exp(-c / x),
              dict(a=30.0, b=4.7e5, c=65.0), np.arange(25.0, 55.1, 5.0)),
}


@pytest.mark.parametrize("factor", CASES)
def test_equation_is_the_printed_formula(factor):
    formula, coefficients, x = CASES[factor]
    np.testing.assert_allclose(fits.EQUATIONS[factor](x, **coefficients),
                               formula(x, **coefficients), rtol=1e-13)
    assert fits.EQUATIONS[factor].names == tuple(coefficients)


@pytest.mark.parametrize("factor", CASES)
def test_synthetic_data_is_hump_shaped_inside_the_sweep(factor):
    formula, coefficients, x = CASES[factor]
    y = formula(x, **coefficients)
    assert 0 < np.argmax(y) < len(x) - 1
    assert 35.0 < y.min() and y.max() < 70.0


@pytest.mark.parametrize("factor", CASES)
def test_fit_recovers_known_coefficients_and_curve(factor):
    formula, coefficients, x = CASES[factor]
    result = fits.fit(factor, x, formula(x, **coefficients))
    assert result.factor == factor and result.names == tuple(coefficients)
    for name, value in coefficients.items():
        assert result.coefficients[name] == pytest.approx(value, rel=1e-4), name
    dense = np.linspace(x.min(), x.max(), 201)
    np.testing.assert_allclose(result.curve(dense), formula(dense, **coefficients), rtol=1e-4)
    assert result.rel_error < 1e-6


def test_fit_from_noisy_data_stays_close():
    formula, coefficients, x = CASES["amplitude"]
    y = formula(x, **coefficients) * (1 + 0.01 * np.random.default_rng(0).standard_normal(x.size))
    result = fits.fit("amplitude", x, y)
    assert result.rel_error < 1.0
    assert result.coefficients["b"] == pytest.approx(coefficients["b"], rel=0.05)


def test_relative_error_is_the_mean_relative_deviation_in_percent():
    assert fits.relative_error([50.0, 100.0], [55.0, 90.0]) == pytest.approx(10.0)


@pytest.mark.parametrize("factor, x, y, message", [
    ("frequency", [15.0, 20.0, 25.0, 30.0], [50.0, 60.0, 55.0, 45.0], "at least"),
    ("amplitude", [2.0, 2.0, 2.0, 3.0], [50.0, 60.0, 55.0, 45.0], "distinct points"),
    ("speed", [1.0, 2.0, 3.0], [1.0, 2.0, 3.0], "allowed: frequency, amplitude, angle"),
    ("angle", [-25.0, 35.0, 45.0], [50.0, 60.0, 55.0], "> 0"),
    ("angle", [25.0, 35.0, 45.0], [50.0, 0.0, 55.0], "nonzero"),
    ("angle", [25.0, 35.0, 45.0], [50.0, 60.0], "equal length"),
])
def test_bad_input_is_refused(factor, x, y, message):
    with pytest.raises(ValueError, match=message):
        fits.fit(factor, x, y)


def test_a_fit_that_jumps_onto_a_plateau_is_called_a_step():
    """Eq. 12 on a rise from 127 to a level of about 150 with scatter and no fall (the
    standard amplitude sweep's shape at 0.6 mm with 3 seeds): the fit is a step onto its
    plateau c; on Eq. 12's own curve (a rise and a fall) it is not."""
    x = np.array([1.5, 1.75, 2.0, 2.25, 2.5, 3.0, 3.5, 4.0, 4.5])
    stepped = fits.fit("amplitude", x, np.array([127.5, 150.0, 161.7, 150.0, 154.6, 143.6, 153.2, 147.0, 142.1]))
    assert stepped.step and fits.is_step(x, stepped.curve(x))
    formula = fits.EQUATIONS["amplitude"]
    smooth = fits.fit("amplitude", x, formula(x, a=200.0, b=4.0, c=100.0))
    assert not smooth.step
