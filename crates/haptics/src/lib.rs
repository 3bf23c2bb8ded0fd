//! Haptic guidance laws: EW spring, rotational box torque, saturation, slew limit, passivity observer/controller.
