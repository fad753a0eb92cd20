"""Time stepping: Newmark's method on M(θ) q̈ + D(θ) q̇ + K(θ) q = f(q, q̇, t) with the rub's contact forces.

``newmark`` is the reference integrator (dense solves, the contact force iterated to a fixed
point) that every faster path is tested against. ``fast_newmark`` is the compiled step loop: its
operator A(θ) = Σ b_h(θ) A_h is solved by the hub-leaf structure (``hub_solve``: the blades'
leaves condensed onto the few θ-dependent hub DOFs by Woodbury), its right-hand side formed in the
same pass (``harmonic_residual``, ``leaf_residual``, ``core_residual``), the contact iteration
restricted to the DOFs the rub reads and loads (``contact_solve``) with Newton's step where the
fixed point does not contract (``contact_newton``). ``step_cost`` counts a step's flops and bytes
for the benchmarks' ceilings.
"""
