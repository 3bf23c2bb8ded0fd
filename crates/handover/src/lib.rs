//! REBA-driven cobot positioning: optimal frame to robot targets, IK and a handover plan.
