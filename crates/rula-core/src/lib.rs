//! RULA, REBA and the two source theses' adaptations (arm-only RULA, IMU REBA profile); pure scoring, no I/O.
