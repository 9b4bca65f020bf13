"""sspheat: SSPH collocation for 2D steady heat conduction, Karamanli & Mugan (2012).

The data flow, one folder a step:

- :mod:`sspheat.geometry`: where the particles are. Domains
  (:mod:`~sspheat.domains`), node sets (:mod:`~sspheat.geometry.nodes`) and their
  generation (:mod:`~sspheat.geometry.node_generation`), neighbour search.
- :mod:`sspheat.approximation`: kernels (:mod:`~sspheat.kernels`), stencils
  and the SSPH weights and sparse operators (:mod:`~sspheat.approximation.basis`).
- :mod:`sspheat.equations`: boundary conditions (:mod:`~sspheat.conditions`),
  the PDE and boundary rows (:mod:`~sspheat.equations.collocation`,
  :mod:`~sspheat.equations.boundary_rows`) and the checked linear solve
  (:mod:`~sspheat.equations.solvers`).
- :mod:`sspheat.verification`: problems with exact or manufactured solutions
  (:mod:`~sspheat.problems`), error norms, the error quadrature and export.

The public modules :mod:`~sspheat.domains`, :mod:`~sspheat.kernels`,
:mod:`~sspheat.conditions` and :mod:`~sspheat.problems` keep their short names.

Examples
--------
>>> import sspheat
>>> nodes = sspheat.uniform_grid(nx=17, ny=37, a=1.0, b=2.0)
>>> problem = sspheat.problems.example3(a=1.0, b=2.0)
>>> sol = sspheat.solve_poisson(nodes, problem.source, problem.dirichlet,
...                             kernel="rsgf", support_factor=2.0)
>>> err = sspheat.l2_error_percent(sol.temperature, problem.exact(*nodes.points.T))
>>> bool(err < 2e-3)   # Eq. (15) in percent
True
"""

import sys

from .approximation import kernels
from .equations import conditions
from .geometry import domains
from .verification import problems
from .approximation.basis import SSPHOperators, SSPHSettings, StencilError, ssph_operators
from .equations.collocation import Solution, solve_poisson
from .equations.conditions import Convection, Dirichlet, HeatFlux, Insulated, Neumann, Robin
from .approximation.kernels import Kernel, revised_gauss, revised_super_gauss
from .geometry.node_generation import mesh_nodes, scattered_nodes
from .geometry.nodes import NodeSet, perturbed_grid, uniform_grid
from .verification.norms import l2_error_percent, max_error
from .equations.solvers import SolveError, SolveInfo
from .verification.problems import Problem

# the public modules keep their short names as modules too (import sspheat.domains,
# from sspheat.problems import Problem): tests outside the project use them
for _module in (conditions, domains, kernels, problems):
    sys.modules[f"{__name__}.{_module.__name__.rpartition('.')[2]}"] = _module
del _module

__version__ = "0.1.0"

__all__ = [
    "Convection", "Dirichlet", "HeatFlux", "Insulated", "Kernel", "Neumann", "NodeSet",
    "Problem", "Robin", "SSPHOperators", "SSPHSettings", "Solution", "SolveError", "SolveInfo",
    "StencilError", "conditions", "domains", "kernels", "l2_error_percent", "max_error",
    "mesh_nodes", "perturbed_grid", "problems", "revised_gauss", "revised_super_gauss",
    "scattered_nodes", "solve_poisson", "ssph_operators", "uniform_grid",
]
