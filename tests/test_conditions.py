"""The boundary conditions' contract: each reduces to T = g or dT/dn + alpha T = g."""

import numpy as np
import pytest

import sspheat
from sspheat.equations.conditions import conditions_for

X, Y = np.array([0.0, 1.0, 2.0]), np.array([1.0, 0.5, 0.0])


@pytest.mark.parametrize("condition, kind, alpha, g", [
    (sspheat.Dirichlet(3.0), "dirichlet", 0.0, [3.0, 3.0, 3.0]),
    (sspheat.Dirichlet(lambda x, y: x + y), "dirichlet", 0.0, [1.0, 1.5, 2.0]),
    (sspheat.Neumann(lambda x, y: 2 * x), "neumann", 0.0, [0.0, 2.0, 4.0]),
    (sspheat.Robin(alpha=2.0, g=1.0), "robin", 2.0, [1.0, 1.0, 1.0]),
    (sspheat.Insulated(), "neumann", 0.0, [0.0, 0.0, 0.0]),
    # k dT/dn = q: dT/dn = q / k
    (sspheat.HeatFlux(q=6.0, conductivity=3.0), "neumann", 0.0, [2.0, 2.0, 2.0]),
    # -k dT/dn = h (T - T_inf): dT/dn + (h/k) T = (h/k) T_inf
    (sspheat.Convection(h=2.0, T_inf=lambda x, y: 10 * y, conductivity=4.0), "robin", 0.5,
     [5.0, 2.5, 0.0]),
])
def test_each_condition_reduces_to_one_form(condition, kind, alpha, g):
    assert condition.kind == kind
    assert condition.alpha == alpha
    np.testing.assert_allclose(condition.data(X, Y), g)


@pytest.mark.parametrize("make, message", [
    (lambda: sspheat.Robin(-1.0, 0.0), "Robin alpha must be a finite number >= 0"),
    (lambda: sspheat.Convection(h=-2.0, T_inf=0.0), "Convection h"),
    (lambda: sspheat.Convection(h=float("nan"), T_inf=0.0), "Convection h"),
    (lambda: sspheat.Convection(h=1.0, T_inf=0.0, conductivity=0.0), "conductivity"),
    (lambda: sspheat.HeatFlux(q=1.0, conductivity=float("nan")), "conductivity"),
    (lambda: sspheat.Neumann(float("inf")), "Neumann g must be finite"),
    (lambda: sspheat.Dirichlet("1.0"), "real number or a callable"),
    (lambda: sspheat.Dirichlet(True), "real number or a callable"),
])
def test_bad_coefficients_and_data_are_refused(make, message):
    with pytest.raises((TypeError, ValueError), match=message):
        make()


def test_callable_data_are_checked_where_evaluated():
    with pytest.raises(ValueError, match="NaN"):
        sspheat.Neumann(lambda x, y: np.nan * x).data(X, Y)
    with pytest.raises(ValueError, match="shape"):
        sspheat.Dirichlet(lambda x, y: np.zeros(2)).data(X, Y)


def test_a_callable_is_dirichlet_on_every_tag():
    f = lambda x, y: x   # noqa: E731
    chosen = conditions_for(f, ["top", "left", "top"])
    assert chosen == {"left": sspheat.Dirichlet(f), "top": sspheat.Dirichlet(f)}


@pytest.mark.parametrize("boundary, message", [
    ({"left": sspheat.Dirichlet(0.0)}, r"tag\(s\) \['right'\] have no condition"),
    ({"left": sspheat.Dirichlet(0.0), "right": sspheat.Insulated(), "top": sspheat.Insulated()},
     r"for tag\(s\) \['top'\] that no boundary node carries"),
    ({"left": sspheat.Insulated(), "right": sspheat.HeatFlux(1.0)}, "fixes the temperature"),
    ({"left": sspheat.Insulated(), "right": sspheat.Convection(0.0, 1.0)}, "fixes the temperature"),
    ({"left": lambda x, y: x, "right": sspheat.Insulated()}, "wrap it as sspheat.Dirichlet"),
    (sspheat.Dirichlet(0.0), "as a mapping"),
    ([sspheat.Dirichlet(0.0)], "a callable T_bar"),
])
def test_mappings_must_cover_exactly_the_tags(boundary, message):
    with pytest.raises((TypeError, ValueError), match=message):
        conditions_for(boundary, ["left", "right"])


def test_one_robin_edge_fixes_the_level():
    chosen = conditions_for({"left": sspheat.Insulated(), "right": sspheat.Convection(1.0, 0.0)},
                            ["left", "right"])
    assert chosen["right"].alpha == 1.0
