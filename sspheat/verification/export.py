"""Export nodal solutions with meshio, to open in ParaView.

SSPH solutions are written as a cloud of vertex cells
(:func:`export_point_cloud`); :func:`fem_reference.export_fem` writes FEM
solutions on their mesh with the same helpers. Both carry ``temperature``
and, where an exact solution is known, ``error`` (numerical minus exact) as
point data.
"""

import importlib.util
import os
from pathlib import Path

import numpy as np

from .._validation import as_points, field_values

FORMATS = (".vtu", ".xdmf")


def check_path(path):
    """``path`` as a Path, if it names a file of :data:`FORMATS` that can be written: not a
    folder, in an existing folder this process may write in (and writable if it exists)."""
    if not isinstance(path, (str, os.PathLike)):
        raise TypeError(f"path must be a file name (a str or a pathlib.Path) ending in "
                        f"{' or '.join(FORMATS)}, got {type(path).__name__}")
    path = Path(path)
    if path.suffix not in FORMATS:
        raise ValueError(f"cannot export to {path.name!r}: use a file name ending in "
                         f"{' or '.join(FORMATS)}")
    if path.suffix == ".xdmf" and importlib.util.find_spec("h5py") is None:
        raise ImportError("writing .xdmf needs the h5py package (pip install h5py); "
                          "or export to .vtu, which needs nothing more")
    if path.is_dir():
        raise IsADirectoryError(f"cannot export to {path}: it is a folder; give the name of a "
                                f"file in it, such as {path / ('solution' + path.suffix)}")
    if not path.parent.exists():
        raise FileNotFoundError(f"cannot export to {path}: folder {path.parent} does not exist")
    if not path.parent.is_dir():
        raise NotADirectoryError(f"cannot export to {path}: {path.parent} is a file, not a "
                                 "folder")
    target = path if path.exists() else path.parent
    if not os.access(target, os.W_OK):
        raise PermissionError(f"cannot export to {path}: no permission to write "
                              f"{'that file' if target == path else 'in folder ' + str(target)}; "
                              "choose a path you may write")
    return path


def write_mesh(mesh, path):
    """``mesh.write(path)`` for a meshio mesh, saying which path the system refused and why
    (a read-only file system, a full disk) instead of meshio's bare error."""
    try:
        mesh.write(path)
    except OSError as exc:
        raise type(exc)(f"could not write {path}: {exc.strerror or exc}; choose a path you "
                        "may write") from exc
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
    return write_mesh(meshio.Mesh(points_3d(points), cells,
                                  point_data=point_data(temperature, exact)), path)
