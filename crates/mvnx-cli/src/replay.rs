//! `mvnx replay`: send a recording as MVN network-stream datagrams (mvn-stream's encoder).

use std::net::{ToSocketAddrs, UdpSocket};
use std::path::PathBuf;
use std::time::{Duration, Instant};

use anyhow::{Context, Result, bail};
use clap::Args;
use mvn_stream::{ETHERNET_DATAGRAM_BYTES, Encoder, EncoderSettings};
use mvnx::{Channel, ChannelSet, Frame, FrameKind, Reader, ReaderSettings};

/// Fastest replay, times the recording's rate.
const MAX_SPEED: f64 = 1000.0;

#[derive(Debug, Args)]
pub(crate) struct ReplayArgs {
    /// The recording (.mvnx or .mvnx.gz).
    file: PathBuf,
    /// Where to send: HOST:PORT (MVN's default port is 9763).
    #[arg(long, value_name = "HOST:PORT")]
    to: String,
    /// Times the recording's rate, in (0, 1000].
    #[arg(long, default_value_t = 1.0)]
    speed: f64,
    /// Character ID of every datagram (0..=255).
    #[arg(long, default_value_t = 0)]
    character: u8,
    /// Largest datagram, bytes (56..=65507); longer samples are split.
    #[arg(long, default_value_t = ETHERNET_DATAGRAM_BYTES)]
    max_datagram_bytes: usize,
}

pub(crate) fn replay(args: &ReplayArgs) -> Result<()> {
    if !(args.speed > 0.0 && args.speed <= MAX_SPEED) {
        bail!(
            "--speed {} is out of range: expected above 0 and at most {MAX_SPEED}",
            args.speed
        );
    }
    let target = args
        .to
        .to_socket_addrs()
        .with_context(|| format!("--to {}: not a HOST:PORT", args.to))?
        .next()
        .with_context(|| format!("--to {}: the name has no address", args.to))?;
    let channels = ChannelSet::NONE
        .with(Channel::Position)
        .with(Channel::Orientation)
        .with(Channel::JointAngle)
        .with(Channel::CenterOfMass);
    let mut reader = Reader::open_with(
        &args.file,
        ReaderSettings {
            channels,
            ..ReaderSettings::default()
        },
    )
    .with_context(|| args.file.display().to_string())?;
    let header = reader.header().clone();
    let encoder = Encoder::new(
        &header,
        EncoderSettings {
            character_id: args.character,
            max_datagram_bytes: args.max_datagram_bytes,
        },
    )
    .with_context(|| args.file.display().to_string())?;
    let local = if target.is_ipv4() {
        "0.0.0.0:0"
    } else {
        "[::]:0"
    };
    let socket = UdpSocket::bind(local).context("binding a UDP socket to send from")?;
    let mut sent = Sent::default();
    sent.send(&socket, target, &encoder.meta_datagram(0))?;
    let mut tpose: Option<Frame> = None;
    let mut frame = Frame::default();
    let mut start: Option<(Instant, f64)> = None;
    let mut last_meta_ms = f64::NEG_INFINITY;
    let mut skipped = 0u64;
    let mut datagrams = Vec::new();
    while reader
        .read_frame(&mut frame)
        .with_context(|| args.file.display().to_string())?
    {
        if frame.kind == FrameKind::TPose {
            tpose = Some(frame.clone());
        }
        if !frame.is_normal() {
            continue;
        }
        let (t0, time0_ms) = *start.get_or_insert_with(|| {
            for d in encoder.scale_datagrams(tpose.as_ref()) {
                // The first scale packets go out before the first sample.
                let _ = sent.send(&socket, target, &d);
            }
            (Instant::now(), frame.time_ms)
        });
        let due =
            Duration::from_secs_f64(((frame.time_ms - time0_ms) / 1000.0 / args.speed).max(0.0));
        if let Some(wait) = (t0 + due).checked_duration_since(Instant::now()) {
            std::thread::sleep(wait);
        }
        let counter = frame
            .index
            .and_then(|i| u32::try_from(i).ok())
            .unwrap_or_else(|| u32::try_from(sent.frames).unwrap_or(u32::MAX));
        if frame.time_ms - last_meta_ms >= 1000.0 {
            sent.send(&socket, target, &encoder.meta_datagram(counter))?;
            last_meta_ms = frame.time_ms;
        }
        datagrams.clear();
        if let Err(e) = encoder.frame_datagrams(&frame, counter, &mut datagrams) {
            skipped += 1;
            if skipped <= 10 {
                eprintln!("mvnx replay: frame {} not sent: {e}", frame.id());
            }
            continue;
        }
        for d in &datagrams {
            sent.send(&socket, target, d)?;
        }
        sent.frames += 1;
    }
    let elapsed = start.map_or(0.0, |(t0, _)| t0.elapsed().as_secs_f64());
    output_set::println(format_args!(
        "replayed {}: {} frames in {} datagrams ({} bytes) to {target} in {elapsed:.3} s; {} frames not sent; {} datagrams refused by the receiver's host",
        args.file.display(),
        sent.frames,
        sent.datagrams,
        sent.bytes,
        skipped,
        sent.refused
    ))?;
    Ok(())
}

#[derive(Debug, Default)]
struct Sent {
    frames: u64,
    datagrams: u64,
    bytes: u64,
    refused: u64,
}

impl Sent {
    fn send(&mut self, socket: &UdpSocket, to: std::net::SocketAddr, d: &[u8]) -> Result<()> {
        match socket.send_to(d, to) {
            Ok(n) => {
                self.datagrams += 1;
                self.bytes += n as u64;
                Ok(())
            }
            // Nobody listening yet (an ICMP port unreachable from an earlier datagram): UDP
            // goes on, as MVN's streamer does.
            Err(e) if e.kind() == std::io::ErrorKind::ConnectionRefused => {
                self.refused += 1;
                Ok(())
            }
            Err(e) => Err(e).with_context(|| format!("sending to {to}")),
        }
    }
}
