"""fem_reference: a scikit-fem Poisson solver for the problems of :mod:`sspheat.problems`.

It solves the same problems on meshes whose vertices are the nodes of
``sspheat.uniform_grid``, so every SSPH number has a finite element number
beside it.

Examples
--------
>>> import fem_reference, sspheat
>>> res = fem_reference.solve_poisson(sspheat.problems.exp_xy(), nx=9, ny=17, element="Q1")
>>> res.nodal_temperature.shape, res.solver
((153,), 'direct')
"""

from sspheat.verification.export import export_point_cloud
from sspheat.verification.quadrature import ErrorQuadrature

from .export import export_fem
from .mesh import node_mesh, tensor_mesh
from .solver import ELEMENTS, FEMResult, solve_on_nodes, solve_poisson

__all__ = ["ELEMENTS", "ErrorQuadrature", "FEMResult", "export_fem", "export_point_cloud",
           "node_mesh", "solve_on_nodes", "solve_poisson", "tensor_mesh"]
