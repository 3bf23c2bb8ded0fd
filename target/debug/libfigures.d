/work/main/target/debug/libfigures.rlib: /work/main/crates/figures/fonts/DejaVuSans.ttf /work/main/crates/figures/src/lib.rs
