"""The compiled IK kernels (numba, nopython, cached on disk): forward kinematics, the Jacobian,
the Levenberg-Marquardt solve with box limits and restarts, the CCD and FABRIK passes, and the
batch of solves run in parallel. Each kernel runs a whole solve without returning to Python, on
an arm's packed chain (:mod:`ik.packed`). Importing this package compiles or loads them: only
commands that solve import it.

Imports: numba, numpy and constants of ``controller.ik``'s modules (the packed layout, the LM
core's rules, the methods' settings).
"""
