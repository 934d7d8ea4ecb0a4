"""Steady 2-D Boussinesq reference solver: Nusselt numbers and onset Rayleigh numbers.

Chebyshev (and Fourier) collocation of the streamfunction-temperature equations,
non-dimensional (lengths in L, times in L^2 / kappa, temperature in dT):

* chebyshev -- points, differentiation matrices with the boundary conditions built
  in, Clenshaw-Curtis weights, interpolation;
* grid      -- the periodic cell and the closed box as operator sets;
* steady    -- residual, Jacobian, damped Newton, continuation in Ra, Nu, roll
  count and linear stability of a steady state;
* linear    -- onset eigenproblems about conduction (the modes seed the branches);
* run       -- the study: ``python -m validation.reference.run [--quick]``.

Importing the package limits BLAS to one thread in this process: the solver's matrices
are small and its LAPACK calls many (scipy's Delaunay interpolation in from_particles
makes one per triangle), so a second BLAS thread gains little, and on a busy host each
call waits for a descheduled thread (docs/validation.md, "The reference solver").
"""

import scipy.linalg  # noqa: F401 - loads scipy's own BLAS, so that the limit reaches it too
from threadpoolctl import threadpool_limits

threadpool_limits(1, user_api="blas")
