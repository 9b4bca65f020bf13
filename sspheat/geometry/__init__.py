"""Where the particles are: domains, node sets and their generation, neighbour search."""
