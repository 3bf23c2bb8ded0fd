//! URDF serial chains: forward kinematics, geometric Jacobian and QP differential IK (clarabel).
