"""Physical core: arm parameters and dynamics, friction, disturbances, kinematics, motor."""
