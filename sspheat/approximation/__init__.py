"""How a field is approximated from the particles: kernels, stencils and the SSPH weights and operators."""
