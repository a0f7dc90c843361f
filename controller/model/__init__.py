"""The arm model: the kinematic chain read from a compiled MuJoCo model (an MJCF, or a URDF
through MuJoCo's importer: ``urdf``), its forward kinematics and Jacobians, and the one home of
rotation math.

Imports: numpy, mujoco, ``controller.errors`` and ``controller.bundled`` only.
"""
