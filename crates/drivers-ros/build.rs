//! The message definitions are read by rosrust's `rosmsg_include!` proc macro from the
//! folders in `ROSRUST_MSG_PATH` (by default the vendored `msg/`, set in the workspace's
//! `.cargo/config.toml`); rebuild when that variable or those files change.

fn main() {
    println!("cargo:rerun-if-changed=msg");
    println!("cargo:rerun-if-env-changed=ROSRUST_MSG_PATH");
    println!("cargo:rerun-if-env-changed=CMAKE_PREFIX_PATH");
}
