"""SSPH basis: weights that map nodal values to estimates of a function and its derivatives.

For an evaluation point x with particles j in its support, SSPH fits the
Taylor polynomial ``f(xi) = P(xi - x) Q(x)`` in the weighted least-squares
sense of Eqs. (5)-(8): ``C Q = D F`` with ``C = sum_j W_j P_j^T P_j`` and
``D = [W_j P_j^T]``. The estimate of a derivative with Taylor index r is row r
of ``K = C^-1 D``; because C is symmetric, row ``c^T K`` equals
``W_j P_j . z`` with ``z = C^-1 c``, one small solve per point and operator.

Offsets are scaled by the smoothing length h before P is formed (which
leaves K unchanged in exact arithmetic and keeps C well conditioned); the
derivative of order (a, b) is then ``a! b! Q_(a,b) / h^(a+b)``.

One module a job: :mod:`.settings` (the validated choices), :mod:`.taylor`
(Taylor terms and the derivatives asked for), :mod:`.engines` (the weights of a
batch of points, by the numba kernel or the numpy reference), :mod:`.growth`
(what to do with unsound stencils), :mod:`.assembly` (CSR matrices),
:mod:`.errors` (:class:`StencilError`) and :mod:`.operators` (the public
:func:`ssph_operators`).

Examples
--------
>>> import numpy as np, sspheat
>>> nodes = sspheat.uniform_grid(9, 9)
>>> ops = sspheat.ssph_operators(nodes, nodes.points[~nodes.boundary], derivatives=("laplacian",))
>>> f = nodes.points[:, 0] ** 2 + 3 * nodes.points[:, 1] ** 2
>>> np.allclose(ops["laplacian"] @ f, 8.0)
True
"""

from ..kernels import CUTOFF
from .errors import StencilError
from .growth import GROWTH_FACTOR, MAX_GROWTH, MAX_GROWTH_STEPS
from .operators import SSPHOperators, _evaluation_points, _operators, ssph_operators
from .settings import (DEFAULT_SUPPORT_FACTOR, DEFAULT_SUPPORT_FACTORS, MAX_ORDER, SSPHSettings,
                       default_stencil_policy, default_support_factor, settings_from)
from .taylor import NAMED_DERIVATIVES, _resolve_derivatives, _taylor_terms, taylor_exponents

# every name sspheat.approximation.basis had before it became a package, which the modules of
# the SSPH
# equations (collocation, boundary rows) import; the underscored ones are for them only
__all__ = ["CUTOFF", "DEFAULT_SUPPORT_FACTOR", "DEFAULT_SUPPORT_FACTORS", "GROWTH_FACTOR",
           "MAX_GROWTH", "MAX_GROWTH_STEPS", "MAX_ORDER", "NAMED_DERIVATIVES", "SSPHOperators",
           "SSPHSettings", "StencilError", "default_stencil_policy", "default_support_factor",
           "settings_from", "ssph_operators", "taylor_exponents", "_evaluation_points",
           "_operators", "_resolve_derivatives", "_taylor_terms"]
