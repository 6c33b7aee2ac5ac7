//! Golden byte vectors: for every message type the exact bytes of the spec
//! (`README.md`, "Worked examples"), checked both ways: encoding the message
//! gives the bytes, decoding the bytes gives the message.
//!
//! The literals were produced by an independent reference encoder written
//! from the spec (Python, bit-by-bit CRC), not by this crate.
#![allow(clippy::unwrap_used)]

use firmware_protocol::{
    encode, Command, Decoder, DeviceInfo, FeedResult, Frame, HeartbeatReply, Message, NackReason,
    SampleBlock, StatusFlags, MAX_FRAME_LEN,
};

const HELLO: [u8; 11] = [
    0xA5, 0x5A, 0x01, 0x01, 0x00, 0x00, 0x01, 0x00, 0x01, 0x38, 0xF7,
];
const START_STREAMING: [u8; 11] = [
    0xA5, 0x5A, 0x01, 0x02, 0x01, 0x00, 0x01, 0x00, 0x03, 0xCB, 0xB3,
];
const STOP_STREAMING: [u8; 10] = [0xA5, 0x5A, 0x01, 0x03, 0x02, 0x00, 0x00, 0x00, 0xAA, 0xA0];
const SET_SAMPLE_RATE: [u8; 14] = [
    0xA5, 0x5A, 0x01, 0x04, 0x03, 0x00, 0x04, 0x00, 0xD0, 0x07, 0x00, 0x00, 0x61, 0x4D,
];
const ZERO: [u8; 11] = [
    0xA5, 0x5A, 0x01, 0x05, 0x04, 0x00, 0x01, 0x00, 0x00, 0xBE, 0x68,
];
const HEARTBEAT: [u8; 18] = [
    0xA5, 0x5A, 0x01, 0x06, 0x05, 0x00, 0x08, 0x00, 0x40, 0x42, 0x0F, 0x00, 0x00, 0x00, 0x00, 0x00,
    0xBA, 0x3C,
];
const HELLO_ACK: [u8; 26] = [
    0xA5, 0x5A, 0x01, 0x81, 0x00, 0x00, 0x10, 0x00, 0x01, 0x00, 0x03, 0x01, 0x78, 0x56, 0x34, 0x12,
    0x02, 0x0C, 0x88, 0x13, 0x10, 0x27, 0x00, 0x00, 0x46, 0x85,
];
const ACK: [u8; 12] = [
    0xA5, 0x5A, 0x01, 0x82, 0x01, 0x00, 0x02, 0x00, 0x03, 0x00, 0x9D, 0x6C,
];
const NACK: [u8; 13] = [
    0xA5, 0x5A, 0x01, 0x83, 0x02, 0x00, 0x03, 0x00, 0x03, 0x00, 0x06, 0xEC, 0x65,
];
const HEARTBEAT_REPLY: [u8; 31] = [
    0xA5, 0x5A, 0x01, 0x84, 0x03, 0x00, 0x15, 0x00, 0x05, 0x00, 0x40, 0x42, 0x0F, 0x00, 0x00, 0x00,
    0x00, 0x00, 0xFB, 0xDE, 0x80, 0x02, 0x00, 0x00, 0x00, 0x00, 0x00, 0x00, 0x01, 0x88, 0xC4,
];
const SAMPLE_BLOCK: [u8; 42] = [
    0xA5, 0x5A, 0x01, 0x85, 0x04, 0x00, 0x20, 0x00, 0x03, 0x04, 0x20, 0xA1, 0x07, 0x00, 0x80, 0xDE,
    0x80, 0x02, 0x00, 0x00, 0x00, 0x00, 0x10, 0x20, 0x00, 0x08, 0xE8, 0x03, 0x02, 0x08, 0xE9, 0x03,
    0x04, 0x08, 0xEA, 0x03, 0x06, 0x08, 0xFF, 0x0F, 0x7A, 0xF3,
];
const NACK_VERSION_MISMATCH: [u8; 13] = [
    0xA5, 0x5A, 0x02, 0x83, 0x07, 0x00, 0x03, 0x00, 0x00, 0x00, 0x01, 0xB8, 0x18,
];

fn block() -> SampleBlock {
    SampleBlock::new(
        0b11,
        500_000,
        42_000_000,
        StatusFlags::STREAM_START | StatusFlags::out_of_range(1),
        &[2048, 1000, 2050, 1001, 2052, 1002, 2054, 4095],
    )
    .unwrap()
}

/// Every golden vector with the frame it encodes.
fn vectors() -> Vec<(&'static str, Frame, &'static [u8])> {
    let mut mismatch = Frame::new(
        7,
        Message::Nack {
            in_reply_to: 0,
            reason: NackReason::VersionMismatch,
        },
    );
    mismatch.version = 2;
    vec![
        (
            "Hello",
            Frame::new(
                0,
                Message::Hello {
                    protocol_version: 1,
                },
            ),
            &HELLO,
        ),
        (
            "StartStreaming",
            Frame::new(
                1,
                Message::Command(Command::StartStreaming { channel_mask: 0b11 }),
            ),
            &START_STREAMING,
        ),
        (
            "StopStreaming",
            Frame::new(2, Message::Command(Command::StopStreaming)),
            &STOP_STREAMING,
        ),
        (
            "SetSampleRate",
            Frame::new(3, Message::Command(Command::SetSampleRate { hz: 2000 })),
            &SET_SAMPLE_RATE,
        ),
        (
            "Zero",
            Frame::new(4, Message::Command(Command::Zero { channel: 0 })),
            &ZERO,
        ),
        (
            "Heartbeat",
            Frame::new(
                5,
                Message::Command(Command::Heartbeat {
                    host_time_us: 1_000_000,
                }),
            ),
            &HEARTBEAT,
        ),
        (
            "HelloAck",
            Frame::new(
                0,
                Message::HelloAck(DeviceInfo {
                    protocol_version: 1,
                    firmware_version: [0, 3, 1],
                    device_id: 0x1234_5678,
                    channel_count: 2,
                    adc_bits: 12,
                    full_scale_mv: 5000,
                    max_sample_rate_hz: 10_000,
                }),
            ),
            &HELLO_ACK,
        ),
        ("Ack", Frame::new(1, Message::Ack { in_reply_to: 3 }), &ACK),
        (
            "Nack",
            Frame::new(
                2,
                Message::Nack {
                    in_reply_to: 3,
                    reason: NackReason::Busy,
                },
            ),
            &NACK,
        ),
        (
            "HeartbeatReply",
            Frame::new(
                3,
                Message::HeartbeatReply(HeartbeatReply {
                    in_reply_to: 5,
                    host_time_us: 1_000_000,
                    device_time_us: 42_000_123,
                    status: StatusFlags::EMPTY,
                    streaming: true,
                }),
            ),
            &HEARTBEAT_REPLY,
        ),
        (
            "SampleBlock",
            Frame::new(4, Message::SampleBlock(block())),
            &SAMPLE_BLOCK,
        ),
        ("Nack (version mismatch)", mismatch, &NACK_VERSION_MISMATCH),
    ]
}

#[test]
fn encode_gives_golden_bytes() {
    for (name, frame, bytes) in vectors() {
        let mut out = [0u8; MAX_FRAME_LEN];
        let n = encode(&frame, &mut out).unwrap();
        assert_eq!(&out[..n], bytes, "{name}");
        assert_eq!(frame.encoded_len(), bytes.len(), "{name}");
    }
}

#[test]
fn decode_gives_golden_message() {
    for (name, frame, bytes) in vectors() {
        let mut decoder = Decoder::<MAX_FRAME_LEN>::new();
        match decoder.feed(bytes) {
            FeedResult::Frame {
                frame: got,
                skipped,
                remaining,
            } => {
                assert_eq!(got, frame, "{name}");
                assert_eq!(skipped, 0, "{name}");
                assert!(remaining.is_empty(), "{name}");
            }
            other => panic!("{name}: {other:?}"),
        }
        assert_eq!(decoder.feed(&[]), FeedResult::Consumed, "{name}");
        assert_eq!(decoder.buffered(), 0, "{name}");
    }
}

#[test]
fn every_message_type_has_a_vector() {
    let mut types: Vec<u8> = vectors().iter().map(|v| v.1.message.msg_type()).collect();
    types.sort_unstable();
    types.dedup();
    assert_eq!(
        types,
        [0x01, 0x02, 0x03, 0x04, 0x05, 0x06, 0x81, 0x82, 0x83, 0x84, 0x85]
    );
}

#[test]
fn golden_sample_block_accessors() {
    let b = block();
    assert_eq!(
        b.channel_counts(0).unwrap().collect::<Vec<_>>(),
        [2048, 2050, 2052, 2054]
    );
    assert_eq!(
        b.channel_counts(1).unwrap().collect::<Vec<_>>(),
        [1000, 1001, 1002, 4095]
    );
    assert_eq!(b.sample_time_ns(3), 42_000_000_000 + 1_500_000);
}
