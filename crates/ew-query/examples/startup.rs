//! Start-up of a haptic process with the lazy surface grid: open an EW file, build the query
//! structure, prepare the lists around the handle's first position (the benches' haptic path's
//! first point), answer the first query, and stop; with a step count after the file, walk that
//! many steps of the path (1 mm each) with the lists extended in the idle time, one brick at
//! most per step, to see how the memory grows. Prints the times and the size of the query
//! structures; run it under `/usr/bin/time -v` for the peak resident memory:
//!
//! ```sh
//! cargo build --release -p ew-query --example startup
//! /usr/bin/time -v target/release/examples/startup path/to/ew.json
//! /usr/bin/time -v target/release/examples/startup path/to/ew.json 200000
//! ```

#![allow(clippy::print_stdout, reason = "an example reports its numbers")]

use std::time::Instant;

use ew_query::shapes;
use ew_query::{Acceleration, ErgonomicWorkspace, EwError, EwFile, QueryCache};

fn main() -> Result<(), EwError> {
    let mut args = std::env::args_os().skip(1);
    let Some(path) = args.next() else {
        println!("usage: startup EW_FILE [STEPS (at most 10000000)]");
        return Ok(());
    };
    let steps = args
        .next()
        .and_then(|s| s.to_str().and_then(|s| s.parse::<usize>().ok()))
        .unwrap_or(0)
        .min(10_000_000);
    let start = Instant::now();
    let file = EwFile::read(path.as_ref())?;
    let ew = ErgonomicWorkspace::from_file_with(&file, Acceleration::LazySurfaceGrid)?;
    drop(file);
    let opened_s = start.elapsed().as_secs_f64();
    // The handle's first position (a real loop reads it from the device).
    let (first, _) = shapes::haptic_path(&ew, 7, 1, 0.001, 0.03);
    let start_prepare = Instant::now();
    ew.prepare_around(&first[0], 0.03, usize::MAX);
    let answer = ew.query(&first[0]);
    let total_s = opened_s + start_prepare.elapsed().as_secs_f64();
    println!(
        "open, validate and build: {:.0} ms; to the first answer (60 mm prepared around it): {:.0} ms, inside {}; {:.2} MB of query structures",
        opened_s * 1e3,
        total_s * 1e3,
        answer.inside,
        ew.acceleration_heap_bytes() as f64 / 1e6
    );
    if steps == 0 {
        return Ok(());
    }
    let (points, _) = shapes::haptic_path(&ew, 7, steps, 0.001, 0.03);
    let mut cache = QueryCache::new();
    let mut built = 0;
    for (i, p) in points.iter().enumerate() {
        std::hint::black_box(ew.query_cached(p, &mut cache));
        let next = p + (p - points[i.saturating_sub(1)]);
        built += ew.prepare_around(&next, 0.01, 1);
    }
    println!(
        "after {steps} steps: {built} bricks built in idle time, {:.2} MB of query structures",
        ew.acceleration_heap_bytes() as f64 / 1e6
    );
    Ok(())
}
