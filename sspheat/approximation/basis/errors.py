"""The error raised when a point has no sound SSPH stencil."""


class StencilError(ValueError):
    """A point's support holds too few particles, or they give an ill-conditioned C.

    Attributes
    ----------
    index : int
        The point whose stencil failed: a row of the operator, or a node index
        when raised by :func:`sspheat.solve_poisson`.
    point : tuple of float
        Its coordinates.
    neighbours : int
        How many particles had a positive weight in its support.
    sufficient_support_factor : float or None
        A support factor that gives this point a sound stencil, if one was found.
    """

    def __init__(self, index, point, neighbours, sufficient_support_factor, detail,
                 what="evaluation point"):
        self.index, self.point, self.neighbours = index, point, neighbours
        self.sufficient_support_factor, self.detail, self.what = (
            sufficient_support_factor, detail, what)
        super().__init__(f"{what} {index} at ({point[0]:.6g}, {point[1]:.6g}) {detail}")

    def relabel(self, index, what):
        """The same error, naming the point by another index (e.g. its node number)."""
        return StencilError(index, self.point, self.neighbours, self.sufficient_support_factor,
                            self.detail, what)
