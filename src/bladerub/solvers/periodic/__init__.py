"""Periodic steady states and their stability.

``forced_response`` solves a linear time-periodic system's response to a harmonic force (Hill's
truncation); ``harmonic_balance`` finds a nonlinear periodic solution by alternating frequency and
time (AFT) with the exact low-rank Jacobian of the contact (``contact_jacobian``);
``continuation`` follows such solutions along a parameter (pseudo-arclength) and ``stability``
takes Floquet multipliers of the one-period map and names the bifurcations.
"""
