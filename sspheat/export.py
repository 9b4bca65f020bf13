"""Export nodal solutions with meshio, to open in ParaView.

SSPH solutions are written as a cloud of vertex cells
(:func:`export_point_cloud`); :func:`fem_reference.export_fem` writes FEM
solutions on their mesh with the same helpers. Both carry ``temperature``
and, where an exact solution is known, ``error`` (numerical minus exact) as
point data.
"""

import importlib.util
from pathlib import Path

import numpy as np

from ._validation import as_points, field_values

FORMATS = (".vtu", ".xdmf")


def check_path(path):
    """``path`` as a Path, if it names a file of :data:`FORMATS` in an existing folder."""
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


def point_data(temperature, exact):
    """meshio point data: the temperature, and its error where ``exact`` is given."""
    data = {"temperature": temperature}
    if exact is not None:
        data["error"] = temperature - exact
    return data


def points_3d(points):
    """(M, 2) points with a zero z column, as VTK wants them."""
    return np.column_stack([points, np.zeros(len(points))])


def export_point_cloud(points, temperature, path, exact=None):
    """Write nodal SSPH values at ``points`` (M, 2) as a vertex cloud to ``path``."""
    import meshio   # imported on use: sspheat does not need it otherwise

    path = check_path(path)
    points = as_points(points)
    temperature = field_values(temperature, len(points), "temperature")
    exact = None if exact is None else field_values(exact, len(points), "exact")
    cells = [("vertex", np.arange(len(points)).reshape(-1, 1))]
    meshio.Mesh(points_3d(points), cells, point_data=point_data(temperature, exact)).write(path)
    return path
