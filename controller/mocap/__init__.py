"""Motion capture: BVH clips (``bvh``, read into the values of ``clip``), the skeleton's forward
kinematics and End Site Jacobians vectorised over frames (``fk``), and a chain of the skeleton
as a reachctl arm, one hinge per rotational channel (``chain``).

Conventions: rotations are intrinsic, applied in the order the file writes the channels, in
degrees in the file and radians at every function; a joint's position channels replace the
matching components of its OFFSET. Positions are in the file's units and axes unless a
``Units`` converts them. An End Site is named after its joint with ``_End`` appended.

Imports: numpy, mujoco, ``controller.model`` and ``controller.errors`` only.
"""
