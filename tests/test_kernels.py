import numpy as np
import pytest
from scipy.integrate import quad

from sspheat import kernels


@pytest.mark.parametrize("name", sorted(kernels.BUILTIN))
@pytest.mark.parametrize("h", [0.3, 1.0])
def test_kernel_integrates_to_one_over_its_support(name, h):
    kernel = kernels.get_kernel(name)
    # radial quadrature of W over the disc r < 2h: 2 pi int_0^{2h} W(r) r dr
    integral, _ = quad(lambda r: 2 * np.pi * r * float(kernel.weight(r, h)), 0.0, 2 * h,
                       limit=200, points=[2 * h * (1 - 1e-9)])
    assert integral == pytest.approx(1.0, rel=1e-8)


def test_paper_kernels_match_notes_constants():
    assert kernels.BUILTIN["rsgf"].normalisation == pytest.approx(1 / (3 + np.exp(-4)))
    assert kernels.BUILTIN["rgf"].normalisation == pytest.approx(1 / (1 - 5 * np.exp(-4)))


@pytest.mark.parametrize("name", sorted(kernels.BUILTIN))
def test_kernels_vanish_outside_support_and_are_positive_inside(name):
    shape = kernels.get_kernel(name).shape
    assert np.all(shape(np.array([2.0, 2.5, 10.0])) == 0.0)
    assert np.all(shape(np.linspace(0.0, 1.999, 50)) > 0.0)


def test_user_callable_gets_its_normalisation_by_quadrature():
    kernel = kernels.get_kernel(lambda q: np.where(q < 2, 2.0 - q, 0.0))
    integral, _ = quad(lambda r: 2 * np.pi * r * float(kernel.weight(r, 1.0)), 0, 2)
    assert integral == pytest.approx(1.0, rel=1e-10)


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
