//! Simulation of the thesis's validation task: leader device, virtual operator, follower, recording, figures.
