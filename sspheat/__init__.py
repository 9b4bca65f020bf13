"""sspheat: SSPH collocation for 2D steady heat conduction, Karamanli & Mugan (2012).

The data flow, one module a step: :mod:`~sspheat.nodes` (particles, with the
neighbour search of :mod:`~sspheat.neighbours`) -> :mod:`~sspheat.stencils`
(supports) -> :mod:`~sspheat.basis` (SSPH weights and sparse operators, with
the kernels of :mod:`~sspheat.kernels`) ->
:mod:`~sspheat.collocation` (PDE and boundary rows, solved by
:mod:`~sspheat.solvers`) -> :mod:`~sspheat.norms` (error norms).
:mod:`~sspheat.problems` holds the paper's examples and more.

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

from . import conditions, domains, kernels, problems
from .basis import SSPHOperators, SSPHSettings, StencilError, ssph_operators
from .collocation import Solution, solve_poisson
from .conditions import Convection, Dirichlet, HeatFlux, Insulated, Neumann, Robin
from .kernels import Kernel, revised_gauss, revised_super_gauss
from .node_generation import mesh_nodes, scattered_nodes
from .nodes import NodeSet, perturbed_grid, uniform_grid
from .norms import l2_error_percent, max_error
from .solvers import SolveError, SolveInfo
from .problems import Problem

__version__ = "0.1.0"

__all__ = [
    "Convection", "Dirichlet", "HeatFlux", "Insulated", "Kernel", "Neumann", "NodeSet",
    "Problem", "Robin", "SSPHOperators", "SSPHSettings", "Solution", "SolveError", "SolveInfo",
    "StencilError", "conditions", "domains", "kernels", "l2_error_percent", "max_error",
    "mesh_nodes", "perturbed_grid", "problems", "revised_gauss", "revised_super_gauss",
    "scattered_nodes", "solve_poisson", "ssph_operators", "uniform_grid",
]
