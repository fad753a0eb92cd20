"""Numerical methods that know nothing of rotors: they take matrices, Fourier series of matrices
and callables, never the model.

Three families, each a subpackage that may import the shared kernels here and nothing of the others:

- ``timestep``: Newmark time integration of the nonlinear, time-varying equations (the reference
  integrator and the compiled step loop with its hub-leaf solves);
- ``modal``: eigenproblems (quadratic, sparse shift-invert, reduced, tracked from speed to speed)
  and the modes of time-periodic systems (the rotating frame, Floquet);
- ``periodic``: periodic steady states (linear forced response, harmonic balance with AFT contact,
  pseudo-arclength continuation, Floquet multipliers of the one-period map).

``dense_kernels`` holds the small compiled dense kernels (row products, in-place LU, banded LU)
that every family may use. The families may also import the base modules and the compiled rub
kernel ``bladerub.contact.law`` (which the step loop calls inside each step).
"""
