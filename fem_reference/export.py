"""Export FEM and SSPH solutions with meshio, to open side by side in ParaView.

FEM solutions are written on their mesh with the vertex values (for P2/Q2,
the values at the vertices; the midside DOFs are not written); SSPH solutions
as a cloud of vertex cells. Both carry ``temperature`` and, where an exact
solution is known, ``error`` (numerical minus exact) as point data.
"""

import importlib.util
from pathlib import Path

import meshio
import numpy as np

from sspheat._validation import as_points, evaluate_field, field_values

from .errors import check_problem
from .solver import FEMResult

FORMATS = (".vtu", ".xdmf")


def _check_path(path):
    path = Path(path)
    if path.suffix not in FORMATS:
        raise ValueError(f"cannot export to {path.name!r}: use a file name ending in "
                         f"{' or '.join(FORMATS)}")
    if path.suffix == ".xdmf" and importlib.util.find_spec("h5py") is None:
        raise ImportError("writing .xdmf needs the h5py package (pip install h5py); "
                          "or export to .vtu, which needs nothing more")
    if not path.parent.exists():
        raise FileNotFoundError(f"cannot export to {path}: folder {path.parent} does not exist")
    return path


def _point_data(temperature, exact):
    data = {"temperature": temperature}
    if exact is not None:
        data["error"] = temperature - exact
    return data


def _points3d(points):
    return np.column_stack([points, np.zeros(len(points))])


def export_fem(result, path, problem=None):
    """Write a :class:`FEMResult` to ``path`` (.vtu, or .xdmf with h5py)."""
    if not isinstance(result, FEMResult):
        raise TypeError(f"result must be a FEMResult, got {type(result).__name__}")
    path = _check_path(path)
    mesh = result.basis.mesh
    cell = "quad" if mesh.t.shape[0] == 4 else "triangle"
    exact = None
    if problem is not None and check_problem(problem).exact is not None:
        exact = evaluate_field(problem.exact, *result.points.T, "exact")
    meshio.Mesh(_points3d(result.points), [(cell, mesh.t.T)],
                point_data=_point_data(result.nodal_temperature, exact)).write(path)
    return path


def export_point_cloud(points, temperature, path, exact=None):
    """Write nodal SSPH values at ``points`` (M, 2) as a vertex cloud to ``path``."""
    path = _check_path(path)
    points = as_points(points)
    temperature = field_values(temperature, len(points), "temperature")
    exact = None if exact is None else field_values(exact, len(points), "exact")
    cells = [("vertex", np.arange(len(points)).reshape(-1, 1))]
    meshio.Mesh(_points3d(points), cells, point_data=_point_data(temperature, exact)).write(path)
    return path
