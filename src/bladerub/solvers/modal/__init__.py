"""Modal analysis: the quadratic eigenproblem and the modes of time-periodic systems.

``eigen`` solves (λ²M + λD + K)φ = 0 densely, by sparse shift-invert (ARPACK, with a proof that no
mode below those asked is missing) or on a reduced basis with a checked error bound; ``tracking``
follows a Campbell diagram's modes from speed to speed (Rayleigh-Ritz with static corrections, an
inertia count by the compiled LDLᴴ of ``ldl_kernels`` through ``inertia``, sums in
``follow_kernels``). Modes of M(θ), D(θ), K(θ) periodic in θ = Ωt share one form,
``periodic_modes.PeriodicModes`` (q = e^{λt}P(Ωt)), found exactly in the turned coordinates where
they make the equations constant (``rotating_frame``) or from the monodromy over a period
(``floquet``); ``cyclic`` splits tuned bladed stages into nodal diameters, the blade-only ones solved on
their own and the rest left to either.
"""
