"""Input checks shared by the public functions.

Every check raises before any heavy work, with a message that names the
argument, what is wrong with it and what to do instead.
"""

import numbers
import sys
import warnings

import numpy as np

MAX_STACK_DEPTH = 50
"""How many frames :func:`warn_caller` looks up for the caller outside the library."""


def as_points(points, name="points"):
    """Return ``points`` as a finite float array of shape (K, 2) (booleans refused: a mask)."""
    refuse_booleans(points, name)
    arr = real_array(points, name)
    if arr.ndim != 2 or arr.shape[1] != 2:
        raise ValueError(f"{name} must have shape (K, 2) (one x, y pair per row), "
                         f"got shape {arr.shape}")
    if arr.shape[0] == 0:
        raise ValueError(f"{name} is empty: pass at least one point")
    check_finite(arr, name)
    return arr


def check_finite(arr, name):
    """Raise if ``arr`` holds NaN or infinite values, naming the first one."""
    bad = ~np.isfinite(arr)
    if bad.any():
        first = np.argwhere(bad)[0]
        raise ValueError(f"{name} contains {int(bad.sum())} NaN or infinite value(s), "
                         f"the first at index {tuple(int(i) for i in first)}; "
                         "all values must be finite")


def positive_number(value, name):
    """Return ``value`` as a float, raising unless it is a finite number > 0."""
    if isinstance(value, bool) or not isinstance(value, numbers.Real):
        raise TypeError(f"{name} must be a positive number, got {value!r}")
    value = float(value)
    if not np.isfinite(value) or value <= 0:
        raise ValueError(f"{name} must be a finite number > 0, got {value!r}")
    return value


def integer_at_least(value, minimum, name):
    """Return ``value`` as an int, raising unless it is an integer >= ``minimum``."""
    if isinstance(value, bool) or not isinstance(value, numbers.Integral):
        raise TypeError(f"{name} must be an integer, got {value!r}")
    if value < minimum:
        raise ValueError(f"{name} must be at least {minimum}, got {value}")
    return int(value)


def one_of(value, choices, name):
    """Return ``value`` if it is one of ``choices``, else raise naming them."""
    if value not in choices:
        listed = ", ".join(repr(c) for c in choices)
        raise ValueError(f"unknown {name} {value!r}; choose one of {listed}")
    return value


def node_indices(index, n, name):
    """Return ``index`` as a 1-D integer array of indices into n nodes."""
    index = np.asarray(index)
    if index.ndim != 1 or not np.issubdtype(index.dtype, np.integer):
        raise TypeError(f"{name} must be a 1-D array of node indices, got {index.dtype} "
                        f"of shape {index.shape}")
    if index.size and (index.min() < 0 or index.max() >= n):
        raise ValueError(f"{name} holds indices outside 0..{n - 1}")
    return index


def field_values(values, n, name):
    """Return ``values`` as a finite float array of shape (n,)."""
    arr = real_array(values, name)
    if arr.ndim == 0:
        arr = np.full(n, float(arr))
    if arr.shape != (n,):
        raise ValueError(f"{name} must have shape ({n},), one value per point, "
                         f"got shape {arr.shape}")
    check_finite(arr, name)
    return arr


def evaluate_field(function, x, y, name):
    """Call ``function(x, y)`` and return a finite array with one value per point.

    A callable that returns booleans (``x > 0.5``) is refused, as boolean
    arrays are where values are measured: it is a mask, not a field.

    >>> evaluate_field(lambda x, y: x > 0.5, np.array([0.0, 1.0]), np.zeros(2), "source")
    Traceback (most recent call last):
    ...
    TypeError: source(x, y) returned booleans (a mask?); return numbers, such as np.where(mask, 1.0, 0.0)
    """
    if not callable(function):
        raise TypeError(f"{name} must be a callable f(x, y), got {type(function).__name__}")
    values = function(x, y)
    if _holds_booleans(values):
        raise TypeError(f"{name}(x, y) returned booleans (a mask?); return numbers, such as "
                        "np.where(mask, 1.0, 0.0)")
    return field_values(values, x.size, f"{name}(x, y)")


def _holds_booleans(values):
    """Whether ``values`` are booleans, an object array of them included (which converts to
    numbers without a word)."""
    kind = _dtype_kind(values)
    if kind == "O":
        return any(isinstance(v, (bool, np.bool_)) for v in np.ravel(values))
    return kind == "b"


def _dtype_kind(values):
    """The numpy dtype kind of ``values``, or None if they are not one array (ragged)."""
    if hasattr(values, "dtype"):
        return values.dtype.kind
    try:
        return np.asarray(values).dtype.kind
    except ValueError:
        return None


def real_array(values, name):
    """Return ``values`` as a float array, refusing complex and non-numeric values.

    ``np.asarray(values, dtype=float)`` drops the imaginary part of complex
    values with only a ``ComplexWarning`` and parses strings as numbers; both
    would turn a caller's mistake into a silently wrong answer. Booleans are
    numbers here (0 and 1), as in numpy arithmetic.

    Examples
    --------
    >>> real_array([1, 2.5, True], "values")
    array([1. , 2.5, 1. ])
    >>> real_array([1 + 2j], "source(x, y)")  # doctest: +ELLIPSIS
    Traceback (most recent call last):
    ...
    TypeError: source(x, y) must be real numbers, got complex values (dtype complex128); ...
    """
    refuse_masked(values, name)
    try:
        arr = np.asarray(values)
    except ValueError as exc:   # a ragged sequence
        raise TypeError(f"{name} must be an array of real numbers; could not convert it "
                        f"({exc})") from None
    if np.iscomplexobj(arr):
        raise TypeError(f"{name} must be real numbers, got complex values (dtype {arr.dtype}); "
                        "pass the real part (np.real) if that is what you mean")
    if arr.dtype.kind in "biuf":
        return arr.astype(float, copy=False)
    # an object array would convert strings such as "1.5" too: accept only real numbers
    if arr.dtype.kind == "O" and all(isinstance(v, numbers.Real) for v in arr.flat):
        return arr.astype(float)
    got = "values that are not real numbers" if arr.dtype.kind == "O" else f"dtype {arr.dtype}"
    raise TypeError(f"{name} must be an array of real numbers, got {got}")


def refuse_masked(values, name):
    """Raise if ``values`` is a masked array: numpy would use its masked entries as they are."""
    if np.ma.isMaskedArray(values):
        raise TypeError(f"{name} is a masked array: its masked values would be used as they are; "
                        "pass np.ma.filled(values, fill) or drop the masked entries")


def refuse_booleans(values, name):
    """Raise if ``values`` holds booleans: where numbers are measured, a mask is a mistake.

    >>> refuse_booleans(np.array([True, False]), "numerical values")
    Traceback (most recent call last):
    ...
    TypeError: numerical values must be numbers, got booleans (a mask?); pass the values themselves
    >>> refuse_booleans(np.array([[True, False]], dtype=object), "xy")
    Traceback (most recent call last):
    ...
    TypeError: xy must be numbers, got booleans (a mask?); pass the values themselves
    """
    if _holds_booleans(values):
        raise TypeError(f"{name} must be numbers, got booleans (a mask?); pass the values "
                        "themselves")


def relative_tolerance(value, name):
    """Return ``value`` as a float, raising unless it is a finite number with 0 < value < 1.

    A relative residual of 1 or more is met by the zero vector, so such a
    tolerance would let an iterative solver stop before doing anything.
    """
    value = positive_number(value, name)
    if value >= 1.0:
        raise ValueError(f"{name} must be a relative tolerance between 0 and 1 (exclusive), "
                         f"got {value!r}: a relative residual of 1 or more is met by x = 0")
    return value


def warn_caller(message, category=UserWarning):
    """Warn, attributing the warning to the first caller outside sspheat and fem_reference.

    A fixed ``stacklevel`` points into the library whenever a check is reached
    through another path; the user needs the line of their own code.
    """
    # by module name, not file: dataclasses' generated __init__ has no file of its own
    frame, level = sys._getframe(1), 2   # stacklevel 2 is warn_caller's caller
    while (frame is not None and level < MAX_STACK_DEPTH
           and frame.f_globals.get("__name__", "").split(".")[0] in ("sspheat", "fem_reference")):
        frame, level = frame.f_back, level + 1
    warnings.warn(message, category, stacklevel=level)

