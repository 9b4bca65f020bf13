"""Export FEM solutions with meshio, to open in ParaView beside SSPH's point clouds.

FEM solutions are written on their mesh with the vertex values (for P2/Q2,
the values at the vertices; the midside DOFs are not written), with the
helpers and point data of :mod:`sspheat.verification.export`.
"""

import meshio

from sspheat._validation import evaluate_field
from sspheat.verification.export import check_path, point_data, points_3d, write_mesh
from sspheat.verification.quadrature import ErrorQuadrature, check_problem

from .solver import FEMResult


def export_fem(result, path, problem=None):
    """Write a :class:`FEMResult` to ``path`` (.vtu, or .xdmf with h5py).

    With a ``problem`` that has an exact solution, its error is written too;
    the result's mesh must then cover the problem's domain (ValueError otherwise).
    """
    if not isinstance(result, FEMResult):
        raise TypeError(f"result must be a FEMResult, got {type(result).__name__}")
    path = check_path(path)
    mesh = result.basis.mesh
    cell = "quad" if mesh.t.shape[0] == 4 else "triangle"
    exact = None
    if problem is not None and check_problem(problem).exact is not None:
        # another problem's exact solution would be written as this result's error
        ErrorQuadrature(mesh, intorder=1).check_within(problem)
        exact = evaluate_field(problem.exact, *result.points.T, "exact")
    return write_mesh(meshio.Mesh(points_3d(result.points), [(cell, mesh.t.T)],
                                  point_data=point_data(result.nodal_temperature, exact)), path)
