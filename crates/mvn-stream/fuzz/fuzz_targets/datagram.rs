//! Fuzz target: any byte sequence, cut into datagrams, through the reassembler and the sample
//! assembler. Nothing may panic; every datagram is counted exactly once.
#![no_main]

use libfuzzer_sys::fuzz_target;
use mvn_stream::{Reassembler, SampleAssembler};

fuzz_target!(|data: &[u8]| {
    let mut reassembler = Reassembler::new();
    let mut samples = SampleAssembler::new();
    // The input is a sequence of datagrams, each preceded by a two-byte big-endian length.
    let mut rest = data;
    let mut pushed = 0u64;
    while rest.len() >= 2 {
        let n = usize::from(u16::from_be_bytes([rest[0], rest[1]])).min(rest.len() - 2);
        let (d, tail) = rest[2..].split_at(n);
        rest = tail;
        pushed += 1;
        if let Ok(Some(m)) = reassembler.push(d) {
            let _ = samples.push(&m);
        }
    }
    let s = reassembler.stats();
    assert_eq!(s.datagrams, pushed);
});
