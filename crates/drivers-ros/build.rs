//! The message definitions are read by rosrust's `rosmsg_include!` proc macro from the
//! folders in `ROSRUST_MSG_PATH`; rebuild when that variable changes.

fn main() {
    println!("cargo:rerun-if-env-changed=ROSRUST_MSG_PATH");
    println!("cargo:rerun-if-env-changed=CMAKE_PREFIX_PATH");
}
