"""Boundary conditions of steady heat conduction, each a case of ``a T + b dT/dn = g``.

``n`` is the outward unit normal and ``k`` the conductivity. Values and data
are numbers or callables ``f(x, y)`` vectorised over arrays; coefficients
(``alpha``, ``h``, ``conductivity``) are numbers.

=====================================  ==============================  =========
condition                              means                           kind
=====================================  ==============================  =========
``Dirichlet(value)``                   ``T = value``                   dirichlet
``Neumann(g)``                         ``dT/dn = g``                   neumann
``Robin(alpha, g)``                    ``dT/dn + alpha T = g``         robin
``Insulated()``                        ``dT/dn = 0``                   neumann
``HeatFlux(q, conductivity=1)``        ``k dT/dn = q`` (q flows in)    neumann
``Convection(h, T_inf, conductivity)`` ``-k dT/dn = h (T - T_inf)``    robin
=====================================  ==============================  =========

Every non-Dirichlet condition reduces to ``dT/dn + alpha T = g``
(:attr:`~BoundaryCondition.alpha`, :meth:`~BoundaryCondition.data`), the one
form both solvers implement. :func:`conditions_for` turns what a user passes
(a callable: Dirichlet everywhere; or a mapping from boundary tag to
condition) into one condition per tag, checking that every tag is covered.

Examples
--------
>>> import numpy as np
>>> from sspheat.equations.conditions import Convection, HeatFlux, conditions_for
>>> c = Convection(h=2.0, T_inf=300.0, conductivity=4.0)
>>> c.kind, c.alpha, c.data(np.array([0.0]), np.array([0.0])).tolist()
('robin', 0.5, [150.0])
>>> HeatFlux(q=10.0, conductivity=2.0).data(np.zeros(2), np.zeros(2)).tolist()
[5.0, 5.0]
>>> sorted(conditions_for(lambda x, y: x + y, {"left", "top"}))
['left', 'top']
"""

import numbers
from abc import ABC, abstractmethod
from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Callable, Union

import numpy as np

from .._validation import evaluate_field, positive_number

Value = Union[float, Callable]

KINDS = ("dirichlet", "neumann", "robin")


def _check_value(value, name):
    """Raise unless ``value`` is a finite real number or a callable."""
    if callable(value):
        return
    if isinstance(value, bool) or not isinstance(value, numbers.Real):
        raise TypeError(f"{name} must be a real number or a callable f(x, y), "
                        f"got {type(value).__name__}")
    if not np.isfinite(value):
        raise ValueError(f"{name} must be finite, got {value!r}")


def _non_negative(value, name):
    if isinstance(value, bool) or not isinstance(value, numbers.Real):
        raise TypeError(f"{name} must be a number >= 0, got {value!r}")
    value = float(value)
    if not np.isfinite(value) or value < 0:
        raise ValueError(f"{name} must be a finite number >= 0, got {value!r}")
    return value


def _values(value, x, y, name):
    """``value`` at the points (x, y): a checked callable, or a constant broadcast."""
    if callable(value):
        return evaluate_field(value, x, y, name)
    return np.full(np.shape(x), float(value))


class BoundaryCondition(ABC):
    """Base of the conditions: ``T = data`` (dirichlet) or ``dT/dn + alpha T = data``."""

    kind = None
    alpha = 0.0
    """The coefficient of T in ``dT/dn + alpha T = g`` (0 but for Robin conditions)."""

    @abstractmethod
    def data(self, x, y):
        """The right-hand side g (or the temperature, for Dirichlet) at the points (x, y)."""


@dataclass(frozen=True)
class Dirichlet(BoundaryCondition):
    """Prescribed temperature, ``T = value``.

    Examples
    --------
    >>> import numpy as np
    >>> Dirichlet(lambda x, y: x * y).data(np.array([2.0]), np.array([3.0])).tolist()
    [6.0]
    """

    value: Value
    kind = "dirichlet"

    def __post_init__(self):
        _check_value(self.value, "Dirichlet value")

    def data(self, x, y):
        return _values(self.value, x, y, "Dirichlet value")


@dataclass(frozen=True)
class Neumann(BoundaryCondition):
    """Prescribed outward normal derivative, ``dT/dn = g``."""

    g: Value
    kind = "neumann"

    def __post_init__(self):
        _check_value(self.g, "Neumann g")

    def data(self, x, y):
        return _values(self.g, x, y, "Neumann g")


@dataclass(frozen=True)
class Robin(BoundaryCondition):
    """``dT/dn + alpha T = g`` with a constant ``alpha >= 0``.

    A negative alpha (heat flowing in where the body is hotter) can make the
    problem ill-posed and is refused.
    """

    alpha: float = field()   # no default: the base class's alpha = 0 is not one
    g: Value = field()
    kind = "robin"

    def __post_init__(self):
        object.__setattr__(self, "alpha", _non_negative(self.alpha, "Robin alpha"))
        _check_value(self.g, "Robin g")

    def data(self, x, y):
        return _values(self.g, x, y, "Robin g")


@dataclass(frozen=True)
class Insulated(BoundaryCondition):
    """No heat crosses the boundary: ``dT/dn = 0``."""

    kind = "neumann"

    def data(self, x, y):
        return np.zeros(np.shape(x))


@dataclass(frozen=True)
class HeatFlux(BoundaryCondition):
    """Heat ``q`` per unit length flowing IN through the boundary: ``k dT/dn = q``.

    With the outward normal n, heat flows in where T rises outward, so a
    positive q warms the body.
    """

    q: Value
    conductivity: float = 1.0
    kind = "neumann"

    def __post_init__(self):
        _check_value(self.q, "HeatFlux q")
        positive_number(self.conductivity, "HeatFlux conductivity")

    def data(self, x, y):
        return _values(self.q, x, y, "HeatFlux q") / self.conductivity


@dataclass(frozen=True)
class Convection(BoundaryCondition):
    """Convection to a fluid at ``T_inf``, film coefficient ``h``: ``-k dT/dn = h (T - T_inf)``.

    As a Robin condition: ``alpha = h / k`` and ``g = h T_inf / k``. A body
    hotter than the fluid loses heat through this boundary.
    """

    h: float
    T_inf: Value
    conductivity: float = 1.0
    kind = "robin"

    def __post_init__(self):
        _non_negative(self.h, "Convection h")
        _check_value(self.T_inf, "Convection T_inf")
        positive_number(self.conductivity, "Convection conductivity")

    @property
    def alpha(self):
        return float(self.h) / self.conductivity

    def data(self, x, y):
        return self.alpha * _values(self.T_inf, x, y, "Convection T_inf")


def conditions_for(boundary, tags):
    """One condition per boundary tag, from a callable or a mapping.

    Parameters
    ----------
    boundary : callable or mapping
        A callable ``T_bar(x, y)`` prescribes the temperature on every tag
        (``Dirichlet(boundary)``); a mapping gives each tag its
        :class:`BoundaryCondition`.
    tags : iterable of str
        The tags the boundary nodes (or facets) carry.

    Returns
    -------
    dict
        ``{tag: condition}`` for exactly the given tags.

    Raises
    ------
    ValueError
        If a tag has no condition, a condition names a tag that is not there,
        or no tag fixes the temperature level (no Dirichlet condition and no
        Robin one with alpha > 0: T would be defined up to a constant).
    TypeError
        If ``boundary`` or a mapped value has the wrong type.

    Examples
    --------
    >>> from sspheat.equations.conditions import Dirichlet, Insulated, conditions_for
    >>> conditions_for({"left": Dirichlet(1.0), "right": Insulated()}, ["left", "right"])
    {'left': Dirichlet(value=1.0), 'right': Insulated()}
    >>> conditions_for({"left": Insulated()}, ["left"])  # doctest: +ELLIPSIS
    Traceback (most recent call last):
    ...
    ValueError: no boundary condition fixes the temperature level ...
    """
    tags = sorted(set(str(t) for t in tags))
    if callable(boundary) and not isinstance(boundary, BoundaryCondition):
        return {tag: Dirichlet(boundary) for tag in tags}
    if isinstance(boundary, BoundaryCondition):
        raise TypeError("pass boundary conditions as a mapping {tag: condition}, e.g. "
                        f"{{{tags[0]!r}: {boundary!r}}}" if tags else
                        "pass boundary conditions as a mapping {tag: condition}")
    if not isinstance(boundary, Mapping):
        raise TypeError("the boundary data must be a callable T_bar(x, y) (Dirichlet everywhere) "
                        "or a mapping from boundary tag to condition, got "
                        f"{type(boundary).__name__}")
    for tag, condition in boundary.items():
        if not isinstance(condition, BoundaryCondition):
            hint = ("; wrap it as sspheat.Dirichlet(...)" if callable(condition)
                    or isinstance(condition, numbers.Real) else "")
            raise TypeError(f"the condition for tag {tag!r} must be a sspheat boundary condition "
                            f"(Dirichlet, Neumann, Robin, Insulated, HeatFlux, Convection), got "
                            f"{type(condition).__name__}{hint}")
    missing = [t for t in tags if t not in boundary]
    extra = sorted(str(t) for t in boundary if t not in tags)
    if missing:
        raise ValueError(f"boundary tag(s) {missing} have no condition; the boundary carries the "
                         f"tags {tags}: give each one a condition")
    if extra:
        raise ValueError(f"conditions given for tag(s) {extra} that no boundary node carries; "
                         f"the boundary's tags are {tags}")
    chosen = {tag: boundary[tag] for tag in tags}
    if not any(c.kind == "dirichlet" or c.alpha > 0 for c in chosen.values()):
        raise ValueError("no boundary condition fixes the temperature level (no Dirichlet "
                         "condition and no Robin or Convection one with alpha > 0): the solution "
                         "would be defined only up to a constant; make at least one tag "
                         "Dirichlet or Robin")
    return chosen
