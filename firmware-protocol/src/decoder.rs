//! Streaming, fixed-capacity frame decoder.
//!
//! Shaped like postcard's `accumulator`: the caller feeds whatever bytes the
//! serial port produced, and each call returns one event plus the input it
//! has not looked at yet. A partial frame is not an error: the bytes are kept
//! and the call returns [`FeedResult::Consumed`].
//!
//! Resynchronisation: when a candidate frame is rejected (bad header, CRC,
//! ...) only its first byte is dropped and the search for the sync word goes
//! on from the next byte, *including the bytes already buffered*. So a
//! corrupted length field or a false sync inside a payload costs at most the
//! frames it overlaps, never the good frame that follows.

use crate::error::DecodeError;
use crate::frame::{crc16, Frame, Header, CRC_LEN, FRAME_OVERHEAD, HEADER_LEN, SYNC};
use crate::message::{check_payload_len, is_version_frozen, Message};
use crate::PROTOCOL_VERSION;

/// What one [`Decoder::feed`] call produced.
///
/// Call `feed` again with `remaining` (even when it is empty, because the
/// decoder may hold buffered bytes that form further frames) until it
/// returns `Consumed`:
///
/// ```
/// # use firmware_protocol::{Decoder, FeedResult, MAX_FRAME_LEN};
/// # let bytes: &[u8] = &[];
/// let mut decoder = Decoder::<MAX_FRAME_LEN>::new();
/// let mut input = bytes;
/// loop {
///     match decoder.feed(input) {
///         FeedResult::Consumed => break,
///         FeedResult::Frame { frame, skipped, remaining } => {
///             // handle frame; `skipped` bytes of garbage preceded it
///             input = remaining;
///         }
///         FeedResult::Error { error, remaining } => {
///             // log error; the decoder has already resynchronised
///             input = remaining;
///         }
///     }
/// }
/// ```
#[allow(
    clippy::large_enum_variant,
    reason = "fixed-size and Copy by design: no allocation, no boxing in no_std"
)]
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum FeedResult<'a> {
    /// Every input byte has been taken and no complete frame is buffered:
    /// feed more bytes when they arrive.
    Consumed,
    /// A frame was decoded.
    Frame {
        /// The frame.
        frame: Frame,
        /// Bytes discarded since the previous decoded frame: garbage, and
        /// the bytes of rejected candidates.
        skipped: usize,
        /// Input not yet looked at.
        remaining: &'a [u8],
    },
    /// A candidate frame was rejected; the decoder has dropped its first
    /// byte and will resynchronise on the next call.
    Error {
        /// Why.
        error: DecodeError,
        /// Input not yet looked at.
        remaining: &'a [u8],
    },
}

/// Running totals of a decoder, for link-quality logging.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct DecoderStats {
    /// Frames decoded.
    pub frames: u64,
    /// Candidate frames rejected.
    pub errors: u64,
    /// Bytes discarded (garbage and rejected candidates).
    pub bytes_skipped: u64,
}

/// Streaming decoder that buffers at most `N` bytes.
///
/// `N` must be at least the longest frame it should accept: use
/// [`MAX_FRAME_LEN`](crate::MAX_FRAME_LEN) on the host and
/// [`MAX_HOST_FRAME_LEN`](crate::MAX_HOST_FRAME_LEN) on a device that only
/// receives commands. Longer frames are rejected with
/// [`DecodeError::Overfull`]. `N` below the 10-byte frame overhead does not
/// compile.
#[derive(Debug, Clone)]
pub struct Decoder<const N: usize> {
    buf: [u8; N],
    len: usize,
    skipped: usize,
    stats: DecoderStats,
}

/// What the buffered bytes amount to.
#[allow(
    clippy::large_enum_variant,
    reason = "fixed-size and Copy by design: no allocation, no boxing in no_std"
)]
enum Step {
    /// This many more bytes are needed to make progress.
    Need(usize),
    /// A frame of this many bytes starts the buffer.
    Frame(Frame, usize),
    /// The candidate that starts the buffer is bad.
    Error(DecodeError),
}

impl<const N: usize> Default for Decoder<N> {
    fn default() -> Self {
        Self::new()
    }
}

impl<const N: usize> Decoder<N> {
    const CAPACITY_OK: () = assert!(
        N >= FRAME_OVERHEAD,
        "Decoder capacity must hold at least a frame header and CRC"
    );

    /// An empty decoder.
    pub const fn new() -> Self {
        #[allow(clippy::let_unit_value)] // forces the compile-time capacity check
        let () = Self::CAPACITY_OK;
        Self {
            buf: [0; N],
            len: 0,
            skipped: 0,
            stats: DecoderStats {
                frames: 0,
                errors: 0,
                bytes_skipped: 0,
            },
        }
    }

    /// Feeds bytes and returns the next event; see [`FeedResult`] for the
    /// calling loop.
    pub fn feed<'a>(&mut self, mut input: &'a [u8]) -> FeedResult<'a> {
        loop {
            match self.step() {
                Step::Frame(frame, len) => {
                    self.remove(len);
                    self.stats.frames += 1;
                    let skipped = core::mem::take(&mut self.skipped);
                    return FeedResult::Frame {
                        frame,
                        skipped,
                        remaining: input,
                    };
                }
                Step::Error(error) => {
                    self.discard(1);
                    self.stats.errors += 1;
                    return FeedResult::Error {
                        error,
                        remaining: input,
                    };
                }
                Step::Need(need) => {
                    if self.len == 0 {
                        // Hunt in the input itself so that garbage is never copied.
                        let start = input
                            .iter()
                            .position(|&b| b == SYNC[0])
                            .unwrap_or(input.len());
                        self.count_skipped(start);
                        input = input.get(start..).unwrap_or(&[]);
                    }
                    if input.is_empty() {
                        return FeedResult::Consumed;
                    }
                    let take = need.min(input.len()).min(N - self.len);
                    let (head, rest) = input.split_at(take);
                    self.buf[self.len..self.len + take].copy_from_slice(head);
                    self.len += take;
                    input = rest;
                }
            }
        }
    }

    /// Drops everything buffered (e.g. after reopening the port). Statistics
    /// are kept.
    pub fn reset(&mut self) {
        self.len = 0;
        self.skipped = 0;
    }

    /// Bytes held that are not yet part of a decoded frame or discarded.
    pub const fn buffered(&self) -> usize {
        self.len
    }

    /// Running totals.
    pub const fn stats(&self) -> DecoderStats {
        self.stats
    }

    /// Judges the buffered bytes.
    fn step(&mut self) -> Step {
        loop {
            let start = self.buf[..self.len]
                .iter()
                .position(|&b| b == SYNC[0])
                .unwrap_or(self.len);
            self.discard(start);
            if self.len < 2 {
                return Step::Need(2 - self.len);
            }
            if self.buf[1] == SYNC[1] {
                break;
            }
            self.discard(1);
        }
        if self.len < HEADER_LEN {
            return Step::Need(HEADER_LEN - self.len);
        }
        let mut head = [0u8; HEADER_LEN];
        head.copy_from_slice(&self.buf[..HEADER_LEN]);
        let header = Header::parse(&head);
        if let Err(e) = check_header(&header) {
            return Step::Error(e);
        }
        let frame_len = header.frame_len();
        if frame_len > N {
            return Step::Error(DecodeError::Overfull {
                frame_len,
                capacity: N,
            });
        }
        if self.len < frame_len {
            return Step::Need(frame_len - self.len);
        }
        let body_end = frame_len - CRC_LEN;
        let computed = crc16(&self.buf[..body_end]);
        let received = u16::from_le_bytes([self.buf[body_end], self.buf[body_end + 1]]);
        if computed != received {
            return Step::Error(DecodeError::CrcMismatch { computed, received });
        }
        match Message::read_payload(header.msg_type, &self.buf[HEADER_LEN..body_end]) {
            Ok(message) => Step::Frame(
                Frame {
                    version: header.version,
                    seq: header.seq,
                    message,
                },
                frame_len,
            ),
            Err(e) => Step::Error(e),
        }
    }

    /// Removes the first `n` buffered bytes as garbage.
    fn discard(&mut self, n: usize) {
        self.remove(n);
        self.count_skipped(n);
    }

    fn count_skipped(&mut self, n: usize) {
        self.skipped = self.skipped.saturating_add(n);
        self.stats.bytes_skipped = self.stats.bytes_skipped.saturating_add(n as u64);
    }

    /// Removes the first `n` buffered bytes.
    fn remove(&mut self, n: usize) {
        let n = n.min(self.len);
        self.buf.copy_within(n..self.len, 0);
        self.len -= n;
    }
}

/// Type, version and length checks that need only the header.
fn check_header(h: &Header) -> Result<(), DecodeError> {
    // The type goes first: whether a version mismatch matters depends on it.
    check_payload_len(h.msg_type, h.len).map_err(|e| match e {
        DecodeError::UnknownType(_) if h.version != PROTOCOL_VERSION => DecodeError::BadVersion {
            found: h.version,
            msg_type: h.msg_type,
        },
        other => other,
    })?;
    if h.version != PROTOCOL_VERSION && !is_version_frozen(h.msg_type) {
        return Err(DecodeError::BadVersion {
            found: h.version,
            msg_type: h.msg_type,
        });
    }
    Ok(())
}

#[cfg(test)]
#[allow(clippy::unwrap_used)]
mod tests {
    use super::*;
    use crate::{encode, Command, NackReason, MAX_FRAME_LEN};
    use std::vec::Vec;

    fn bytes_of(frame: &Frame) -> Vec<u8> {
        let mut out = [0u8; MAX_FRAME_LEN];
        let n = encode(frame, &mut out).unwrap();
        out[..n].to_vec()
    }

    /// Runs the canonical feed loop; returns frames and errors in order.
    fn drain<const N: usize>(
        d: &mut Decoder<N>,
        mut input: &[u8],
    ) -> (Vec<(Frame, usize)>, Vec<DecodeError>) {
        let (mut frames, mut errors) = (Vec::new(), Vec::new());
        loop {
            match d.feed(input) {
                FeedResult::Consumed => return (frames, errors),
                FeedResult::Frame {
                    frame,
                    skipped,
                    remaining,
                } => {
                    frames.push((frame, skipped));
                    input = remaining;
                }
                FeedResult::Error { error, remaining } => {
                    errors.push(error);
                    input = remaining;
                }
            }
        }
    }

    #[test]
    fn frame_hidden_inside_a_bad_candidate_is_found() {
        // A sync + header claiming a long sample block, followed at once by a
        // complete good frame: the good frame sits inside the bogus span and
        // must still come out once the bogus candidate fails its CRC.
        let good = bytes_of(&Frame::new(7, Message::Ack { in_reply_to: 3 }));
        let mut stream = Vec::from([0xA5, 0x5A, PROTOCOL_VERSION, 0x85, 0, 0, 18, 0]);
        stream.extend_from_slice(&good);
        stream.extend_from_slice(&[0; 20]);
        let mut d = Decoder::<MAX_FRAME_LEN>::new();
        let (frames, errors) = drain(&mut d, &stream);
        assert_eq!(errors.len(), 1);
        assert!(
            matches!(errors[0], DecodeError::CrcMismatch { .. }),
            "{errors:?}"
        );
        assert_eq!(frames.len(), 1);
        assert_eq!(frames[0].0, Frame::new(7, Message::Ack { in_reply_to: 3 }));
        assert_eq!(frames[0].1, 8);
    }

    #[test]
    fn small_decoder_rejects_long_frames_as_overfull() {
        let block =
            crate::SampleBlock::new(1, 1000, 0, crate::StatusFlags::EMPTY, &[1; 8]).unwrap();
        let long = bytes_of(&Frame::new(0, Message::SampleBlock(block)));
        let short = bytes_of(&Frame::new(1, Message::Command(Command::StopStreaming)));
        let mut d = Decoder::<{ crate::MAX_HOST_FRAME_LEN }>::new();
        let mut stream = long.clone();
        stream.extend_from_slice(&short);
        let (frames, errors) = drain(&mut d, &stream);
        assert_eq!(
            errors,
            [DecodeError::Overfull {
                frame_len: long.len(),
                capacity: crate::MAX_HOST_FRAME_LEN
            }]
        );
        assert_eq!(frames.len(), 1);
        assert_eq!(frames[0].0.seq, 1);
        assert_eq!(frames[0].1, long.len());
    }

    #[test]
    fn version_rules() {
        let mut hello = Frame::new(
            0,
            Message::Hello {
                protocol_version: 9,
            },
        );
        hello.version = 9;
        let mut nack = Frame::new(
            1,
            Message::Nack {
                in_reply_to: 0,
                reason: NackReason::VersionMismatch,
            },
        );
        nack.version = 9;
        let mut ack = Frame::new(2, Message::Ack { in_reply_to: 0 });
        ack.version = 9;
        let mut stream = bytes_of(&hello);
        stream.extend(bytes_of(&nack));
        stream.extend(bytes_of(&ack));
        let mut d = Decoder::<MAX_FRAME_LEN>::new();
        let (frames, errors) = drain(&mut d, &stream);
        assert_eq!(
            frames.iter().map(|f| f.0).collect::<Vec<_>>(),
            [hello, nack]
        );
        assert_eq!(
            errors,
            [DecodeError::BadVersion {
                found: 9,
                msg_type: 0x82
            }]
        );
    }

    #[test]
    fn reset_drops_partial_frame() {
        let good = bytes_of(&Frame::new(5, Message::Ack { in_reply_to: 1 }));
        let mut d = Decoder::<MAX_FRAME_LEN>::new();
        assert_eq!(d.feed(&good[..5]), FeedResult::Consumed);
        assert_eq!(d.buffered(), 5);
        d.reset();
        assert_eq!(d.buffered(), 0);
        let (frames, errors) = drain(&mut d, &good);
        assert_eq!((frames.len(), errors.len()), (1, 0));
        assert_eq!(d.stats().frames, 1);
    }
}
