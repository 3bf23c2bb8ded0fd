//! Fuzz target: any bytes through the MVNX reader and the REBA scorer.
//!
//! The reader must never panic, hang or allocate without bound: every input
//! ends in frames and at most one stream error. Element text is bounded by
//! `max_element_bytes`, so memory stays small whatever the input.
#![no_main]

use libfuzzer_sys::fuzz_target;
use mvnx::rula_core::reba::profile::TaskInputs;
use mvnx::{Frame, FrameScorer, Reader, ReaderSettings, ScoringSettings};

fuzz_target!(|data: &[u8]| {
    let settings = ReaderSettings {
        // Small, so that inputs of a few KiB reach the limit path too.
        max_element_bytes: 2048,
        ..ReaderSettings::default()
    };
    let Ok(mut reader) = Reader::with_settings(data, settings) else {
        return;
    };
    let scorer = FrameScorer::new(
        reader.header(),
        ScoringSettings::standard(TaskInputs::default()),
    )
    .ok();
    let mut frame = Frame::default();
    // A frame-local error lets the reader go on; a stream error ends it.
    let mut steps = 0usize;
    loop {
        steps += 1;
        assert!(steps < 1_000_000, "reader does not make progress");
        match reader.read_frame(&mut frame) {
            Ok(true) => {
                if let Some(scorer) = &scorer {
                    let _ = scorer.score(&frame);
                }
            }
            Ok(false) => break,
            Err(e) => {
                let _ = e.to_string();
                if !e.is_frame_local() {
                    assert!(!reader.read_frame(&mut frame).unwrap_or(true));
                    break;
                }
            }
        }
    }
});
