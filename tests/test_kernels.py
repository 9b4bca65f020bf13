import numpy as np
import pytest
from scipy.integrate import dblquad

from sspheat import kernels


# G = 1 / (2 I) with I = int_0^2 shape(q) q dq, worked by hand: W = G / (pi h^2) shape(r/h)
# integrates over the disc r < 2h to 2 G I. rsgf and rgf with u = q^2 (as in docs/paper.md);
# Wendland with q = 2s and the Beta integrals
# int_0^1 s (1-s)^4 ds = 1/30, int_0^1 s^2 (1-s)^4 ds = 1/105, so I = 4 (4/105 + 1/30) = 2/7.
CLOSED_FORM_G = {
    "rsgf": 1 / (3 + np.exp(-4)),       # I = (3 + e^-4) / 2
    "rgf": 1 / (1 - 5 * np.exp(-4)),    # I = (1 - e^-4) / 2 - 2 e^-4
    "gaussian": 1 / (1 - np.exp(-4)),   # I = (1 - e^-4) / 2
    "wendland_c2": 7 / 4,               # I = 2/7
    "constant": 1 / 4,                  # I = 2
}


def tent(q):
    """A user kernel: I = int_0^2 (2 - q) q dq = 4/3, so G = 3/8."""
    return np.where(q < 2, 2.0 - q, 0.0)


def integral_over_disc(function, radius):
    """int int function(r) over the disc r < radius, in Cartesian coordinates.

    Four times the quarter disc x, y > 0 (W is radial): the kink of a kernel at r = 0 then
    sits at a corner of the domain, where the adaptive quadrature resolves it cheaply.
    """
    def chord(x):
        return np.sqrt(max(radius**2 - x**2, 0.0))

    value, _ = dblquad(lambda y, x: function(np.hypot(x, y)), 0.0, radius, 0.0, chord,
                       epsabs=1e-12, epsrel=1e-10)
    return 4.0 * value


def test_every_builtin_kernel_has_a_closed_form_normalisation():
    assert set(CLOSED_FORM_G) == set(kernels.BUILTIN)


@pytest.mark.parametrize("name", sorted(CLOSED_FORM_G))
def test_normalisation_equals_its_closed_form(name):
    assert kernels.BUILTIN[name].normalisation == pytest.approx(CLOSED_FORM_G[name], rel=1e-14)


@pytest.mark.parametrize("kernel", sorted(kernels.BUILTIN) + [tent],
                         ids=lambda k: getattr(k, "__name__", k))
@pytest.mark.parametrize("h", [0.3, 1.0])
def test_weight_integrates_to_one_over_the_plane(kernel, h):
    # an independent 2D quadrature (Cartesian, the kernel's own weight W(r, h)); the support
    # edge is the disc's edge, so the Gaussian's jump there costs no accuracy
    kernel = kernels.get_kernel(kernel)
    integral = integral_over_disc(lambda r: float(kernel.weight(r, h)), 2 * h)
    assert integral == pytest.approx(1.0, rel=1e-9)


def test_user_callable_gets_the_closed_form_normalisation():
    assert kernels.get_kernel(tent).normalisation == pytest.approx(3 / 8, rel=1e-12)


@pytest.mark.parametrize("name", sorted(kernels.BUILTIN))
def test_kernels_vanish_outside_support_and_are_positive_inside(name):
    shape = kernels.get_kernel(name).shape
    assert np.all(shape(np.array([2.0, 2.5, 10.0])) == 0.0)
    assert np.all(shape(np.linspace(0.0, 1.999, 50)) > 0.0)


def test_unknown_kernel_name_lists_the_choices():
    with pytest.raises(ValueError, match="unknown kernel 'gauss'.*'rsgf'"):
        kernels.get_kernel("gauss")


@pytest.mark.parametrize("bad", [lambda q: np.ones_like(q), lambda q: -np.ones_like(q),
                                 lambda q: q[:2]])
def test_bad_kernel_callables_are_rejected(bad):
    with pytest.raises(ValueError, match="kernel callable"):
        kernels.get_kernel(bad)


def test_kernel_of_wrong_type_is_rejected():
    with pytest.raises(TypeError, match="kernel must be"):
        kernels.get_kernel(3)


def test_kernels_are_radial_and_refuse_strings():
    from sspheat import kernels

    for name, kernel in kernels.BUILTIN.items():
        q = np.array([0.3, 1.0, 1.9, 2.5])
        np.testing.assert_array_equal(kernel.shape(-q), kernel.shape(q), err_msg=name)
        with pytest.raises(TypeError, match="array of real numbers"):
            kernel.shape("1")
