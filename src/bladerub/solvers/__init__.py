"""Numerical methods that know nothing of rotors: they take matrices, Fourier series of matrices
and callables.

``modal`` (the quadratic eigenproblem: dense, sparse shift-invert, or reduced with a checked
error bound), ``floquet`` (modes of time-periodic systems), ``newmark`` (the reference Newmark
integrator with iterated contact), ``hubsolve`` (the hub-leaf solver for A(θ) = Σ b_h(θ) A_h, its
core by its uncoupled blocks or as a band), ``contactsolve`` (that solve restricted to the DOFs the
rub reads and loads), ``contactnewton`` (Newton's step on the blades' penetrations, where the
contact iteration's fixed point does not contract),
``harmonicresidual`` (the residual's compiled product), ``leafresidual`` and ``coreresidual`` (the
leaves' and the core's rows of the step's right-hand side taken through their inverses in the same
pass), ``fastnewmark`` (the compiled Newmark
loop) and ``stepcost`` (its flops and bytes per step), ``harmonic`` (periodic steady states of
linear time-periodic systems), ``harmonic_balance`` and ``contact_jacobian`` (nonlinear ones by
AFT, with a low-rank exact Jacobian), ``continuation`` (pseudo-arclength) and ``stability``
(Floquet multipliers of a one-period map). They may import the base modules and the compiled rub
kernel ``bladerub.contact.law`` (which the step loop calls inside each step), never
``bladerub.model``.
"""
