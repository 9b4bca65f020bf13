"""The equations on the particles: boundary conditions, the collocation rows, and the checked linear solve."""
