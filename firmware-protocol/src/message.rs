//! The messages of the protocol and their payload layouts.
//!
//! Message type bytes encode the direction: `0x01..=0x7F` host→device,
//! `0x81..=0xFF` device→host. `Hello`, `HelloAck` and `Nack` are
//! *version-frozen*: their type byte and payload layout never change in a
//! future protocol version, so two sides of different versions can still
//! tell each other so.

use crate::block::{SampleBlock, BLOCK_HEADER_LEN, MAX_BLOCK_PAYLOAD_LEN};
use crate::error::DecodeError;
use crate::status::StatusFlags;

/// Message type bytes (the header's `type` field).
pub mod msg_type {
    /// Host→device: handshake request ([`Message::Hello`](crate::Message::Hello)).
    pub const HELLO: u8 = 0x01;
    /// Host→device: [`Command::StartStreaming`](crate::Command::StartStreaming).
    pub const START_STREAMING: u8 = 0x02;
    /// Host→device: [`Command::StopStreaming`](crate::Command::StopStreaming).
    pub const STOP_STREAMING: u8 = 0x03;
    /// Host→device: [`Command::SetSampleRate`](crate::Command::SetSampleRate).
    pub const SET_SAMPLE_RATE: u8 = 0x04;
    /// Host→device: [`Command::Zero`](crate::Command::Zero).
    pub const ZERO: u8 = 0x05;
    /// Host→device: [`Command::Heartbeat`](crate::Command::Heartbeat).
    pub const HEARTBEAT: u8 = 0x06;
    /// Device→host: [`Message::HelloAck`](crate::Message::HelloAck).
    pub const HELLO_ACK: u8 = 0x81;
    /// Device→host: [`Message::Ack`](crate::Message::Ack).
    pub const ACK: u8 = 0x82;
    /// Device→host: [`Message::Nack`](crate::Message::Nack).
    pub const NACK: u8 = 0x83;
    /// Device→host: [`Message::HeartbeatReply`](crate::Message::HeartbeatReply).
    pub const HEARTBEAT_REPLY: u8 = 0x84;
    /// Device→host: [`Message::SampleBlock`](crate::Message::SampleBlock).
    pub const SAMPLE_BLOCK: u8 = 0x85;
}

use msg_type as t;

/// Every frame of the protocol, in both directions.
#[allow(
    clippy::large_enum_variant,
    reason = "fixed-size and Copy by design: no allocation, no boxing in no_std"
)]
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Message {
    /// Host→device handshake request: the protocol version the host speaks.
    /// Version-frozen.
    Hello {
        /// The host's [`PROTOCOL_VERSION`](crate::PROTOCOL_VERSION).
        protocol_version: u8,
    },
    /// Host→device command; the device answers `Ack`, `Nack` or, for
    /// `Heartbeat`, `HeartbeatReply`.
    Command(Command),
    /// Device→host answer to a `Hello` of the device's own version.
    /// Version-frozen.
    HelloAck(DeviceInfo),
    /// Device→host: the command with sequence number `in_reply_to` was carried out.
    Ack {
        /// `seq` of the host frame being acknowledged.
        in_reply_to: u16,
    },
    /// Device→host: the frame with sequence number `in_reply_to` was refused.
    /// Version-frozen.
    Nack {
        /// `seq` of the host frame being refused.
        in_reply_to: u16,
        /// Why.
        reason: NackReason,
    },
    /// Device→host answer to [`Command::Heartbeat`].
    HeartbeatReply(HeartbeatReply),
    /// Device→host block of ADC counts.
    SampleBlock(SampleBlock),
}

/// Host→device commands other than the handshake.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Command {
    /// Start streaming sample blocks of the channels in `channel_mask`
    /// (bit `i` = channel `i`). Restarting while streaming changes the mask.
    StartStreaming {
        /// Channels to stream.
        channel_mask: u8,
    },
    /// Stop streaming; blocks already queued may still arrive before the Ack.
    StopStreaming,
    /// Set the per-channel sample rate. Only while not streaming (`Nack Busy`
    /// otherwise). The timer may round it: the true interval is in each
    /// block's `sample_interval_ns`.
    SetSampleRate {
        /// Requested scans per second, 1..=`max_sample_rate_hz`.
        hz: u32,
    },
    /// Tare `channel`: make its present reading the zero (measuring centre).
    /// Blocks sampled while the tare settles carry `TARE_IN_PROGRESS`.
    Zero {
        /// Channel to tare.
        channel: u8,
    },
    /// Liveness check and clock probe; the device echoes `host_time_us`.
    Heartbeat {
        /// Host clock in µs, opaque to the device.
        host_time_us: u64,
    },
}

/// What the device tells about itself in `HelloAck`.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct DeviceInfo {
    /// The protocol version the device speaks.
    pub protocol_version: u8,
    /// Firmware version as `[major, minor, patch]`.
    pub firmware_version: [u8; 3],
    /// Device id (e.g. a hash of the MCU's unique id), for logs.
    pub device_id: u32,
    /// Analog channels wired (channel ids are `0..channel_count`).
    pub channel_count: u8,
    /// ADC resolution in bits (counts are `0..2^adc_bits`).
    pub adc_bits: u8,
    /// Sensor voltage, in mV, that gives the full-scale count (ADC reference
    /// times the input divider ratio), for [`Calibration`](crate::Calibration).
    pub full_scale_mv: u16,
    /// Highest per-channel sample rate the device accepts, in Hz.
    pub max_sample_rate_hz: u32,
}

impl DeviceInfo {
    /// Sensor voltage at the full-scale count, in volts.
    pub fn full_scale_volts(&self) -> f32 {
        f32::from(self.full_scale_mv) / 1000.0
    }
}

/// The device's answer to `Heartbeat`.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct HeartbeatReply {
    /// `seq` of the `Heartbeat` frame.
    pub in_reply_to: u16,
    /// The `host_time_us` of the `Heartbeat`, echoed.
    pub host_time_us: u64,
    /// Device clock in µs since boot when the reply was made.
    pub device_time_us: u64,
    /// Present status (sensor alarms, out of range, ...).
    pub status: StatusFlags,
    /// Whether the device is streaming.
    pub streaming: bool,
}

/// Why the device refused a host frame (one byte on the wire).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
#[repr(u8)]
pub enum NackReason {
    /// `Hello` carried a protocol version the device does not speak; the
    /// `Nack`'s header carries the device's version.
    VersionMismatch = 1,
    /// A command arrived before a successful `Hello`.
    NotReady = 2,
    /// An argument is malformed (e.g. an empty channel mask).
    InvalidArgument = 3,
    /// `SetSampleRate` outside `1..=max_sample_rate_hz`.
    SampleRateOutOfRange = 4,
    /// A channel id at or above the device's `channel_count`.
    NoSuchChannel = 5,
    /// Not possible in the present state (e.g. `SetSampleRate` while streaming).
    Busy = 6,
    /// The sensor or ADC hardware failed to carry the command out.
    HardwareFault = 7,
    /// The firmware knows the command but does not implement it.
    Unsupported = 8,
}

impl NackReason {
    /// The reason for a wire code, if defined.
    pub const fn from_code(code: u8) -> Option<Self> {
        Some(match code {
            1 => Self::VersionMismatch,
            2 => Self::NotReady,
            3 => Self::InvalidArgument,
            4 => Self::SampleRateOutOfRange,
            5 => Self::NoSuchChannel,
            6 => Self::Busy,
            7 => Self::HardwareFault,
            8 => Self::Unsupported,
            _ => return None,
        })
    }

    /// Wire code.
    pub const fn code(self) -> u8 {
        self as u8
    }
}

impl Message {
    /// The header's message type byte.
    pub const fn msg_type(&self) -> u8 {
        match self {
            Self::Hello { .. } => t::HELLO,
            Self::Command(Command::StartStreaming { .. }) => t::START_STREAMING,
            Self::Command(Command::StopStreaming) => t::STOP_STREAMING,
            Self::Command(Command::SetSampleRate { .. }) => t::SET_SAMPLE_RATE,
            Self::Command(Command::Zero { .. }) => t::ZERO,
            Self::Command(Command::Heartbeat { .. }) => t::HEARTBEAT,
            Self::HelloAck(_) => t::HELLO_ACK,
            Self::Ack { .. } => t::ACK,
            Self::Nack { .. } => t::NACK,
            Self::HeartbeatReply(_) => t::HEARTBEAT_REPLY,
            Self::SampleBlock(_) => t::SAMPLE_BLOCK,
        }
    }

    /// Whether the device sends this message (as opposed to the host).
    pub const fn is_from_device(&self) -> bool {
        self.msg_type() & 0x80 != 0
    }

    /// Payload length in bytes.
    pub fn payload_len(&self) -> usize {
        match self {
            Self::SampleBlock(block) => block.payload_len(),
            // Fixed-size payloads always have a length.
            other => fixed_payload_len(other.msg_type()).unwrap_or(0),
        }
    }

    /// Writes the payload; `out` is exactly [`Self::payload_len`] bytes.
    pub(crate) fn write_payload(&self, out: &mut [u8]) {
        match *self {
            Self::Hello { protocol_version } => put(out, 0, &[protocol_version]),
            Self::Command(cmd) => match cmd {
                Command::StartStreaming { channel_mask } => put(out, 0, &[channel_mask]),
                Command::StopStreaming => {}
                Command::SetSampleRate { hz } => put(out, 0, &hz.to_le_bytes()),
                Command::Zero { channel } => put(out, 0, &[channel]),
                Command::Heartbeat { host_time_us } => put(out, 0, &host_time_us.to_le_bytes()),
            },
            Self::HelloAck(info) => {
                put(out, 0, &[info.protocol_version]);
                put(out, 1, &info.firmware_version);
                put(out, 4, &info.device_id.to_le_bytes());
                put(out, 8, &[info.channel_count, info.adc_bits]);
                put(out, 10, &info.full_scale_mv.to_le_bytes());
                put(out, 12, &info.max_sample_rate_hz.to_le_bytes());
            }
            Self::Ack { in_reply_to } => put(out, 0, &in_reply_to.to_le_bytes()),
            Self::Nack {
                in_reply_to,
                reason,
            } => {
                put(out, 0, &in_reply_to.to_le_bytes());
                put(out, 2, &[reason.code()]);
            }
            Self::HeartbeatReply(r) => {
                put(out, 0, &r.in_reply_to.to_le_bytes());
                put(out, 2, &r.host_time_us.to_le_bytes());
                put(out, 10, &r.device_time_us.to_le_bytes());
                put(out, 18, &r.status.bits().to_le_bytes());
                put(out, 20, &[u8::from(r.streaming)]);
            }
            Self::SampleBlock(ref block) => block.write_payload(out),
        }
    }

    /// Decodes a payload whose length has already been checked with
    /// [`check_payload_len`].
    pub(crate) fn read_payload(msg_type: u8, p: &[u8]) -> Result<Self, DecodeError> {
        let invalid = |field| DecodeError::InvalidField { msg_type, field };
        let msg = match msg_type {
            t::HELLO => Self::Hello {
                protocol_version: u8_at(p, 0),
            },
            t::START_STREAMING => Self::Command(Command::StartStreaming {
                channel_mask: u8_at(p, 0),
            }),
            t::STOP_STREAMING => Self::Command(Command::StopStreaming),
            t::SET_SAMPLE_RATE => Self::Command(Command::SetSampleRate { hz: u32_at(p, 0) }),
            t::ZERO => Self::Command(Command::Zero {
                channel: u8_at(p, 0),
            }),
            t::HEARTBEAT => Self::Command(Command::Heartbeat {
                host_time_us: u64_at(p, 0),
            }),
            t::HELLO_ACK => Self::HelloAck(DeviceInfo {
                protocol_version: u8_at(p, 0),
                firmware_version: [u8_at(p, 1), u8_at(p, 2), u8_at(p, 3)],
                device_id: u32_at(p, 4),
                channel_count: u8_at(p, 8),
                adc_bits: u8_at(p, 9),
                full_scale_mv: u16_at(p, 10),
                max_sample_rate_hz: u32_at(p, 12),
            }),
            t::ACK => Self::Ack {
                in_reply_to: u16_at(p, 0),
            },
            t::NACK => Self::Nack {
                in_reply_to: u16_at(p, 0),
                reason: NackReason::from_code(u8_at(p, 2)).ok_or(invalid("reason"))?,
            },
            t::HEARTBEAT_REPLY => Self::HeartbeatReply(HeartbeatReply {
                in_reply_to: u16_at(p, 0),
                host_time_us: u64_at(p, 2),
                device_time_us: u64_at(p, 10),
                status: StatusFlags::from_bits(u16_at(p, 18)),
                streaming: match u8_at(p, 20) {
                    0 => false,
                    1 => true,
                    _ => return Err(invalid("streaming")),
                },
            }),
            t::SAMPLE_BLOCK => Self::SampleBlock(SampleBlock::read_payload(msg_type, p)?),
            other => return Err(DecodeError::UnknownType(other)),
        };
        Ok(msg)
    }
}

/// Payload length of the fixed-size message types; `None` for the sample
/// block (variable) and for unknown types.
const fn fixed_payload_len(msg_type: u8) -> Option<usize> {
    Some(match msg_type {
        t::HELLO | t::START_STREAMING | t::ZERO => 1,
        t::STOP_STREAMING => 0,
        t::SET_SAMPLE_RATE => 4,
        t::HEARTBEAT => 8,
        t::HELLO_ACK => 16,
        t::ACK => 2,
        t::NACK => 3,
        t::HEARTBEAT_REPLY => 21,
        _ => return None,
    })
}

/// Whether a message type keeps its layout in every protocol version.
pub(crate) const fn is_version_frozen(msg_type: u8) -> bool {
    matches!(msg_type, t::HELLO | t::HELLO_ACK | t::NACK)
}

/// Checks a header's type and length before the payload arrives, so that a
/// corrupted header is rejected after 8 bytes instead of stalling the decoder
/// for a bogus length.
pub(crate) fn check_payload_len(msg_type: u8, len: u16) -> Result<(), DecodeError> {
    let n = usize::from(len);
    let ok = match fixed_payload_len(msg_type) {
        Some(fixed) => n == fixed,
        None if msg_type == t::SAMPLE_BLOCK => {
            n > BLOCK_HEADER_LEN && n <= MAX_BLOCK_PAYLOAD_LEN && (n - BLOCK_HEADER_LEN) % 2 == 0
        }
        None => return Err(DecodeError::UnknownType(msg_type)),
    };
    if ok {
        Ok(())
    } else {
        Err(DecodeError::BadLength { msg_type, len })
    }
}

// Field accessors. Lengths are checked before decoding, so the fallbacks
// (zeros) are unreachable; they exist only so that no input can panic.
fn field<const K: usize>(p: &[u8], at: usize) -> [u8; K] {
    p.get(at..at + K)
        .and_then(|s| <[u8; K]>::try_from(s).ok())
        .unwrap_or([0; K])
}
fn u8_at(p: &[u8], at: usize) -> u8 {
    field::<1>(p, at)[0]
}
fn u16_at(p: &[u8], at: usize) -> u16 {
    u16::from_le_bytes(field(p, at))
}
fn u32_at(p: &[u8], at: usize) -> u32 {
    u32::from_le_bytes(field(p, at))
}
fn u64_at(p: &[u8], at: usize) -> u64 {
    u64::from_le_bytes(field(p, at))
}
fn put(out: &mut [u8], at: usize, bytes: &[u8]) {
    if let Some(dst) = out.get_mut(at..at + bytes.len()) {
        dst.copy_from_slice(bytes);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn nack_codes_round_trip() {
        for code in 0..=255u8 {
            if let Some(r) = NackReason::from_code(code) {
                assert_eq!(r.code(), code);
            } else {
                assert!(code == 0 || code > 8);
            }
        }
    }

    #[test]
    fn direction_bit() {
        assert!(!Message::Hello {
            protocol_version: 1
        }
        .is_from_device());
        assert!(Message::Ack { in_reply_to: 0 }.is_from_device());
    }

    #[test]
    fn length_checks() {
        assert_eq!(check_payload_len(t::ACK, 2), Ok(()));
        assert!(check_payload_len(t::ACK, 3).is_err());
        assert_eq!(
            check_payload_len(0x42, 0),
            Err(DecodeError::UnknownType(0x42))
        );
        assert!(check_payload_len(t::SAMPLE_BLOCK, BLOCK_HEADER_LEN as u16).is_err());
        assert!(check_payload_len(t::SAMPLE_BLOCK, BLOCK_HEADER_LEN as u16 + 2).is_ok());
        assert!(check_payload_len(t::SAMPLE_BLOCK, BLOCK_HEADER_LEN as u16 + 3).is_err());
        assert!(check_payload_len(t::SAMPLE_BLOCK, MAX_BLOCK_PAYLOAD_LEN as u16).is_ok());
        assert!(check_payload_len(t::SAMPLE_BLOCK, MAX_BLOCK_PAYLOAD_LEN as u16 + 2).is_err());
    }
}
