/work/main/target/debug/deps/figures-1d0b26a99b745c89.d: crates/figures/src/lib.rs crates/figures/src/../fonts/DejaVuSans.ttf

/work/main/target/debug/deps/libfigures-1d0b26a99b745c89.rlib: crates/figures/src/lib.rs crates/figures/src/../fonts/DejaVuSans.ttf

/work/main/target/debug/deps/libfigures-1d0b26a99b745c89.rmeta: crates/figures/src/lib.rs crates/figures/src/../fonts/DejaVuSans.ttf

crates/figures/src/lib.rs:
crates/figures/src/../fonts/DejaVuSans.ttf:
