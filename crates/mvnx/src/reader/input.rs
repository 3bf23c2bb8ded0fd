//! The byte layers under the XML parser: the input count for progress bars, gzip detection,
//! and the line count and element-size bound quick-xml reads through.

use std::io::{BufRead, BufReader, Read};
use std::sync::Arc;
use std::sync::atomic::{AtomicU64, Ordering};

/// A shared count of input bytes read (compressed bytes for gzip files), for progress bars.
#[derive(Debug, Clone, Default)]
pub struct InputProgress(Arc<AtomicU64>);

impl InputProgress {
    /// Bytes read from the input so far.
    #[must_use]
    pub fn bytes_read(&self) -> u64 {
        self.0.load(Ordering::Relaxed)
    }
}

/// A `Read` that counts the bytes it hands out into an [`InputProgress`].
#[derive(Debug)]
pub(super) struct CountingRead<R> {
    pub(super) inner: R,
    pub(super) progress: InputProgress,
}

impl<R: Read> Read for CountingRead<R> {
    fn read(&mut self, buf: &mut [u8]) -> std::io::Result<usize> {
        let n = self.inner.read(buf)?;
        self.progress.0.fetch_add(n as u64, Ordering::Relaxed);
        Ok(n)
    }
}

/// The text layer under quick-xml: counts lines and bounds element size.
#[derive(Debug)]
pub(super) struct Tracked<R> {
    pub(super) inner: R,
    pub(super) consumed: u64,
    pub(super) newlines: u64,
    /// Bytes consumed since the last `>` that ended a consumed chunk (an upper bound).
    pub(super) run: usize,
    pub(super) limit: usize,
    pub(super) over_limit: bool,
}

impl<R: BufRead> Read for Tracked<R> {
    fn read(&mut self, buf: &mut [u8]) -> std::io::Result<usize> {
        let available = self.fill_buf()?;
        let n = available.len().min(buf.len());
        buf[..n].copy_from_slice(&available[..n]);
        self.consume(n);
        Ok(n)
    }
}

impl<R: BufRead> BufRead for Tracked<R> {
    fn fill_buf(&mut self) -> std::io::Result<&[u8]> {
        if self.over_limit {
            return Err(std::io::Error::other(TooLargeMarker));
        }
        self.inner.fill_buf()
    }

    fn consume(&mut self, amount: usize) {
        if let Ok(available) = self.inner.fill_buf() {
            let chunk = &available[..amount.min(available.len())];
            self.newlines += chunk.iter().filter(|&&b| b == b'\n').count() as u64;
            // quick-xml consumes a tag up to and including its `>`, and text up to the next
            // `<`: a chunk ending in `>` ends a tag, so the run starts again.
            if chunk.last() == Some(&b'>') {
                self.run = 0;
            } else {
                self.run += chunk.len();
            }
            if self.run > self.limit {
                // Only now look where the last tag ended.
                self.run = match chunk.iter().rposition(|&b| b == b'>') {
                    Some(i) => chunk.len() - i - 1,
                    None => self.run,
                };
                self.over_limit = self.run > self.limit;
            }
        }
        self.consumed += amount as u64;
        self.inner.consume(amount);
    }
}

/// The io error payload that marks an over-long element.
#[derive(Debug)]
pub(super) struct TooLargeMarker;

impl std::fmt::Display for TooLargeMarker {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str("element larger than the limit")
    }
}

impl std::error::Error for TooLargeMarker {}

/// Detects gzip by its magic bytes and wraps the input accordingly.
pub(super) fn maybe_gunzip<R: Read + Send + 'static>(
    input: R,
) -> std::io::Result<Box<dyn BufRead + Send>> {
    let mut buffered = BufReader::with_capacity(64 << 10, input);
    let head = buffered.fill_buf()?;
    if head.len() >= 2 && head[0] == 0x1f && head[1] == 0x8b {
        let decoder = flate2::bufread::MultiGzDecoder::new(buffered);
        Ok(Box::new(BufReader::with_capacity(64 << 10, decoder)))
    } else {
        Ok(Box::new(buffered))
    }
}
