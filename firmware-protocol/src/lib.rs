//! Wire protocol of the vibrotwin sensor gateway.
//!
//! The gateway is a microcontroller with a hardware-timed ADC that samples
//! the analog outputs of the bench's laser sensors (an HG-C1030 on the
//! trough, a heap gauge on a second channel) and streams blocks of counts to
//! the host over a serial line; the host sends it commands. This crate is the
//! one definition of those bytes, shared by the firmware and the host: it is
//! `no_std`, never allocates, and never panics on input.
//!
//! * [`Message`] (with [`Command`], [`DeviceInfo`], [`HeartbeatReply`],
//!   [`SampleBlock`], [`StatusFlags`], [`NackReason`]) is every frame's content.
//! * [`encode`] writes a [`Frame`] (sequence number + message) into a buffer.
//! * [`Decoder`] turns a byte stream back into frames, resynchronising by
//!   itself after noise.
//! * [`Calibration`] maps ADC counts to millimetres and back.
//!
//! The byte-level specification is the crate's `README.md`.
#![no_std]
#![forbid(unsafe_code)]
#![warn(missing_docs)]

#[cfg(any(test, feature = "std"))]
extern crate std;

mod block;
mod calibration;
mod decoder;
mod error;
mod frame;
mod message;
mod status;

pub use block::{SampleBlock, MAX_COUNTS_PER_BLOCK};
pub use calibration::Calibration;
pub use decoder::{Decoder, DecoderStats, FeedResult};
pub use error::{BlockError, DecodeError, EncodeError};
pub use frame::{encode, Frame, CRC_LEN, FRAME_OVERHEAD, HEADER_LEN, SYNC};
pub use message::{msg_type, Command, DeviceInfo, HeartbeatReply, Message, NackReason};
pub use status::StatusFlags;

/// Protocol version spoken by this crate (the header's `version` byte).
pub const PROTOCOL_VERSION: u8 = 1;

/// Most channels a block can carry (channel ids `0..MAX_CHANNELS`).
pub const MAX_CHANNELS: u8 = 4;

/// Most scans (samples per channel) in one [`SampleBlock`].
pub const MAX_SAMPLES_PER_BLOCK: usize = 64;

/// Largest payload of any message (a full four-channel sample block).
pub const MAX_PAYLOAD_LEN: usize = block::MAX_BLOCK_PAYLOAD_LEN;

/// Largest frame of any message: a buffer this long fits every frame.
pub const MAX_FRAME_LEN: usize = FRAME_OVERHEAD + MAX_PAYLOAD_LEN;

/// Largest host→device frame: the capacity a device's command decoder needs.
pub const MAX_HOST_FRAME_LEN: usize = FRAME_OVERHEAD + 8;

/// The device stops streaming when it has received no valid frame from the
/// host for this long; the host sends `Heartbeat` at least once a second.
pub const HOST_TIMEOUT_MS: u32 = 5000;
