//! Error types of the encoder, the decoder and the sample-block constructor.
//!
//! `Display` is written by hand because `thiserror` needs std; the
//! `std::error::Error` impls exist only with the `std` feature.

use core::fmt;

/// Why a frame could not be encoded.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[non_exhaustive]
pub enum EncodeError {
    /// The output buffer is shorter than the encoded frame.
    BufferTooSmall {
        /// Bytes the frame needs.
        needed: usize,
        /// Bytes the buffer has.
        available: usize,
    },
}

impl fmt::Display for EncodeError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Self::BufferTooSmall { needed, available } => write!(
                f,
                "output buffer too small: frame needs {needed} bytes, buffer has {available}"
            ),
        }
    }
}

/// Why a candidate frame was rejected by the [`Decoder`](crate::Decoder).
///
/// After any of these the decoder has already dropped the first byte of the
/// rejected candidate and resumes the search for a sync word from the next
/// byte, so the caller only needs to log (or count) the error.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[non_exhaustive]
pub enum DecodeError {
    /// The CRC of the frame does not match its contents.
    CrcMismatch {
        /// CRC computed over the received bytes.
        computed: u16,
        /// CRC carried by the frame.
        received: u16,
    },
    /// The length field is impossible for this message type (or larger than
    /// [`MAX_PAYLOAD_LEN`](crate::MAX_PAYLOAD_LEN)).
    BadLength {
        /// Message type byte of the frame.
        msg_type: u8,
        /// Payload length the header claims.
        len: u16,
    },
    /// The frame is valid by its header but longer than this decoder's
    /// capacity `N`.
    Overfull {
        /// Total frame length in bytes.
        frame_len: usize,
        /// The decoder's capacity.
        capacity: usize,
    },
    /// The message type byte is not defined by this protocol version.
    UnknownType(u8),
    /// The header's protocol version differs from
    /// [`PROTOCOL_VERSION`](crate::PROTOCOL_VERSION) on a message type whose
    /// layout is not frozen across versions.
    BadVersion {
        /// Version byte of the frame.
        found: u8,
        /// Message type byte of the frame.
        msg_type: u8,
    },
    /// The CRC is good but a payload field has a value the protocol forbids.
    InvalidField {
        /// Message type byte of the frame.
        msg_type: u8,
        /// Name of the offending field.
        field: &'static str,
    },
}

impl fmt::Display for DecodeError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Self::CrcMismatch { computed, received } => write!(
                f,
                "CRC mismatch: computed {computed:#06x}, frame carries {received:#06x}"
            ),
            Self::BadLength { msg_type, len } => {
                write!(
                    f,
                    "bad payload length {len} for message type {msg_type:#04x}"
                )
            }
            Self::Overfull {
                frame_len,
                capacity,
            } => write!(
                f,
                "frame of {frame_len} bytes exceeds decoder capacity of {capacity} bytes"
            ),
            Self::UnknownType(t) => write!(f, "unknown message type {t:#04x}"),
            Self::BadVersion { found, msg_type } => write!(
                f,
                "protocol version {found} on message type {msg_type:#04x}, expected {}",
                crate::PROTOCOL_VERSION
            ),
            Self::InvalidField { msg_type, field } => {
                write!(f, "invalid field `{field}` in message type {msg_type:#04x}")
            }
        }
    }
}

/// Why a [`SampleBlock`](crate::SampleBlock) could not be built.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[non_exhaustive]
pub enum BlockError {
    /// The channel mask is zero or names a channel at or above
    /// [`MAX_CHANNELS`](crate::MAX_CHANNELS).
    BadChannelMask(u8),
    /// No samples were given.
    Empty,
    /// More than [`MAX_SAMPLES_PER_BLOCK`](crate::MAX_SAMPLES_PER_BLOCK)
    /// samples per channel.
    TooManySamples {
        /// Samples per channel that were given.
        per_channel: usize,
    },
    /// The number of counts is not a multiple of the number of channels.
    Ragged {
        /// Counts given.
        counts: usize,
        /// Channels in the mask.
        channels: usize,
    },
}

impl fmt::Display for BlockError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Self::BadChannelMask(m) => write!(f, "invalid channel mask {m:#04x}"),
            Self::Empty => f.write_str("sample block without samples"),
            Self::TooManySamples { per_channel } => write!(
                f,
                "{per_channel} samples per channel, at most {} allowed",
                crate::MAX_SAMPLES_PER_BLOCK
            ),
            Self::Ragged { counts, channels } => write!(
                f,
                "{counts} counts cannot be split evenly over {channels} channels"
            ),
        }
    }
}

#[cfg(feature = "std")]
impl std::error::Error for EncodeError {}
#[cfg(feature = "std")]
impl std::error::Error for DecodeError {}
#[cfg(feature = "std")]
impl std::error::Error for BlockError {}
