//! Parse and score throughput on an in-memory recording (criterion).
//!
//! `cargo bench -p mvnx --bench throughput -- --warm-up-time 1 --measurement-time 3`
//! The large-file figures (≥ 250 MB, peak memory) come from the CLI, see docs/BENCHMARKS.md.

use criterion::{Criterion, Throughput, criterion_group, criterion_main};
use mvnx::rula_core::reba::profile::TaskInputs;
use mvnx::synthetic;
use mvnx::{
    ChannelSet, Configuration, Frame, FrameScorer, Reader, ReaderSettings, ScoringSettings, Writer,
    WriterSettings,
};

/// 2,000 frames of the synthetic task cycle, six decimals, like MVN Studio writes.
fn recording() -> Vec<u8> {
    let header = synthetic::header(Configuration::FullBody, 60.0, 4);
    let mut writer =
        Writer::new(Vec::new(), &header, WriterSettings { decimals: Some(6) }).expect("header");
    for i in 0..2000u32 {
        let t = f64::from(i) / 60.0;
        let frame = synthetic::frame(
            &header,
            &synthetic::task_cycle_pose(t),
            u64::from(i),
            t * 1000.0,
        );
        writer.write_frame(&frame).expect("frame");
    }
    writer.finish().expect("finish")
}

fn read(bytes: &[u8], channels: ChannelSet, score: bool) -> u64 {
    let settings = ReaderSettings {
        channels,
        ..ReaderSettings::default()
    };
    let mut reader = Reader::with_settings(bytes, settings).expect("header");
    let scorer = FrameScorer::new(
        reader.header(),
        ScoringSettings::standard(TaskInputs::default()),
    )
    .expect("names");
    let mut frame = Frame::default();
    let mut total = 0u64;
    while reader.read_frame(&mut frame).expect("frame") {
        if score {
            total += u64::from(scorer.score(&frame).expect("score").reba.score);
        } else {
            total += frame.ordinal;
        }
    }
    total
}

fn throughput(c: &mut Criterion) {
    let bytes = recording();
    let scoring = FrameScorer::channels_for(&ScoringSettings::standard(TaskInputs::default()));
    let mut group = c.benchmark_group("mvnx");
    group.throughput(Throughput::Bytes(bytes.len() as u64));
    group.sample_size(10);
    group.bench_function("parse_all_channels", |b| {
        b.iter(|| read(&bytes, ChannelSet::ALL, false));
    });
    group.bench_function("parse_scoring_channels", |b| {
        b.iter(|| read(&bytes, scoring, false));
    });
    group.bench_function("parse_and_score", |b| {
        b.iter(|| read(&bytes, scoring, true));
    });
    group.bench_function("parse_all_and_score", |b| {
        b.iter(|| read(&bytes, ChannelSet::ALL, true));
    });
    group.finish();
}

criterion_group!(benches, throughput);
criterion_main!(benches);
