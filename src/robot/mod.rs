//! Robot models from URDF: links, joints, limits, forward kinematics and analytic inverse kinematics.
