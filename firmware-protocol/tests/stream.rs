//! Decoder behaviour on realistic and hostile byte streams: partial frames,
//! back-to-back frames, garbage, corruption and resynchronisation.
#![allow(clippy::unwrap_used, clippy::large_enum_variant)]

use firmware_protocol::{
    encode, Command, DecodeError, Decoder, EncodeError, FeedResult, Frame, Message, SampleBlock,
    StatusFlags, MAX_FRAME_LEN, SYNC,
};

type HostDecoder = Decoder<MAX_FRAME_LEN>;

fn bytes_of(frame: &Frame) -> Vec<u8> {
    let mut out = [0u8; MAX_FRAME_LEN];
    let n = encode(frame, &mut out).unwrap();
    out[..n].to_vec()
}

fn block_frame(seq: u16) -> Frame {
    let counts: Vec<u16> = (0..128).map(|i| 2000 + i).collect();
    let block = SampleBlock::new(0b11, 1_000_000, 5_000_000, StatusFlags::EMPTY, &counts).unwrap();
    Frame::new(seq, Message::SampleBlock(block))
}

fn ack(seq: u16) -> Frame {
    Frame::new(seq, Message::Ack { in_reply_to: seq })
}

#[derive(Debug, PartialEq)]
enum Event {
    Frame(Frame, usize),
    Error(DecodeError),
}

/// The canonical calling loop.
fn drain(d: &mut HostDecoder, mut input: &[u8]) -> Vec<Event> {
    let mut events = Vec::new();
    loop {
        match d.feed(input) {
            FeedResult::Consumed => return events,
            FeedResult::Frame {
                frame,
                skipped,
                remaining,
            } => {
                events.push(Event::Frame(frame, skipped));
                input = remaining;
            }
            FeedResult::Error { error, remaining } => {
                events.push(Event::Error(error));
                input = remaining;
            }
        }
    }
}

#[test]
fn byte_by_byte_partial_frames() {
    let frames = [block_frame(1), ack(2), block_frame(3)];
    let stream: Vec<u8> = frames.iter().flat_map(bytes_of).collect();
    let mut d = HostDecoder::new();
    let mut got = Vec::new();
    for &b in &stream {
        got.extend(drain(&mut d, &[b]));
    }
    let want: Vec<Event> = frames.iter().map(|f| Event::Frame(*f, 0)).collect();
    assert_eq!(got, want);
    assert_eq!(d.buffered(), 0);
}

#[test]
fn partial_frame_is_not_an_error() {
    let bytes = bytes_of(&block_frame(9));
    let mut d = HostDecoder::new();
    assert_eq!(d.feed(&bytes[..100]), FeedResult::Consumed);
    assert_eq!(d.buffered(), 100);
    assert_eq!(
        drain(&mut d, &bytes[100..]),
        [Event::Frame(block_frame(9), 0)]
    );
}

#[test]
fn two_frames_in_one_buffer() {
    let mut stream = bytes_of(&ack(1));
    let first_len = stream.len();
    stream.extend(bytes_of(&block_frame(2)));
    let mut d = HostDecoder::new();
    match d.feed(&stream) {
        FeedResult::Frame {
            frame, remaining, ..
        } => {
            assert_eq!(frame, ack(1));
            // `remaining` tells how much was used: exactly the first frame.
            assert_eq!(remaining.len(), stream.len() - first_len);
            assert_eq!(drain(&mut d, remaining), [Event::Frame(block_frame(2), 0)]);
        }
        other => panic!("{other:?}"),
    }
}

#[test]
fn garbage_before_between_and_after_is_skipped_and_counted() {
    // Garbage that includes lone sync bytes and a sync byte pair start.
    let junk_a = [0x00, 0xFF, 0xA5, 0x13, 0x5A, 0x42];
    let junk_b = [0xA5, 0xA5, 0x00];
    let junk_c = [0x5A, 0x5A, 0x01, 0x02, 0x03];
    let mut stream = junk_a.to_vec();
    stream.extend(bytes_of(&ack(1)));
    stream.extend(junk_b);
    stream.extend(bytes_of(&block_frame(2)));
    stream.extend(junk_c);
    for chunk in [1, 3, 7, stream.len()] {
        let mut d = HostDecoder::new();
        let mut got = Vec::new();
        for piece in stream.chunks(chunk) {
            got.extend(drain(&mut d, piece));
        }
        assert_eq!(
            got,
            [
                Event::Frame(ack(1), junk_a.len()),
                Event::Frame(block_frame(2), junk_b.len())
            ],
            "chunk {chunk}"
        );
        assert_eq!(d.buffered(), 0, "trailing garbage holds no sync byte");
        assert_eq!(
            d.stats().bytes_skipped,
            (junk_a.len() + junk_b.len() + junk_c.len()) as u64
        );
        assert_eq!(d.stats().frames, 2);
    }
}

#[test]
fn trailing_sync_byte_waits_for_more() {
    let mut stream = bytes_of(&ack(1));
    stream.push(SYNC[0]);
    let mut d = HostDecoder::new();
    assert_eq!(drain(&mut d, &stream), [Event::Frame(ack(1), 0)]);
    assert_eq!(d.buffered(), 1);
}

#[test]
fn corrupted_crc_then_next_frame_decodes() {
    let mut bad = bytes_of(&block_frame(1));
    let last = bad.len() - 1;
    bad[last] ^= 0x01;
    let bad_len = bad.len();
    let mut stream = bad;
    stream.extend(bytes_of(&ack(2)));
    let mut d = HostDecoder::new();
    let got = drain(&mut d, &stream);
    assert_eq!(got.len(), 2, "{got:?}");
    assert!(matches!(
        got[0],
        Event::Error(DecodeError::CrcMismatch { .. })
    ));
    assert_eq!(got[1], Event::Frame(ack(2), bad_len));
    assert_eq!(d.stats().errors, 1);
}

#[test]
fn corrupted_payload_byte_is_a_crc_error() {
    let mut bad = bytes_of(&block_frame(1));
    bad[40] ^= 0x80;
    let mut stream = bad;
    stream.extend(bytes_of(&block_frame(2)));
    let mut d = HostDecoder::new();
    let got = drain(&mut d, &stream);
    assert!(matches!(
        got[0],
        Event::Error(DecodeError::CrcMismatch { .. })
    ));
    assert!(matches!(got.last(), Some(Event::Frame(f, _)) if f.seq == 2));
}

#[test]
fn over_long_length_field_is_rejected_from_the_header() {
    // A sample-block header claiming 0xFFFF payload bytes: rejected after the
    // 8 header bytes, without waiting for 65 kB.
    let mut stream = vec![0xA5, 0x5A, 0x01, 0x85, 0x00, 0x00, 0xFF, 0xFF];
    stream.extend(bytes_of(&ack(2)));
    let mut d = HostDecoder::new();
    let got = drain(&mut d, &stream);
    assert_eq!(
        got,
        [
            Event::Error(DecodeError::BadLength {
                msg_type: 0x85,
                len: 0xFFFF
            }),
            Event::Frame(ack(2), 8)
        ]
    );
}

#[test]
fn wrong_length_for_fixed_type() {
    let mut stream = vec![0xA5, 0x5A, 0x01, 0x82, 0x00, 0x00, 0x05, 0x00];
    stream.extend(bytes_of(&ack(3)));
    let mut d = HostDecoder::new();
    let got = drain(&mut d, &stream);
    assert_eq!(
        got[0],
        Event::Error(DecodeError::BadLength {
            msg_type: 0x82,
            len: 5
        })
    );
    assert_eq!(got[1], Event::Frame(ack(3), 8));
}

#[test]
fn unknown_type_and_bad_version() {
    let mut stream = vec![0xA5, 0x5A, 0x01, 0x7E, 0x00, 0x00, 0x00, 0x00];
    let mut old = bytes_of(&ack(4));
    old[2] = 0; // version 0, not a frozen type
    stream.extend(&old);
    stream.extend(bytes_of(&ack(5)));
    let mut d = HostDecoder::new();
    let got = drain(&mut d, &stream);
    assert_eq!(
        got,
        [
            Event::Error(DecodeError::UnknownType(0x7E)),
            Event::Error(DecodeError::BadVersion {
                found: 0,
                msg_type: 0x82
            }),
            Event::Frame(ack(5), 8 + old.len())
        ]
    );
}

#[test]
fn invalid_field_with_good_crc() {
    // A HeartbeatReply whose `streaming` byte is 2: CRC is fine, field is not.
    let reply = firmware_protocol::HeartbeatReply {
        in_reply_to: 1,
        host_time_us: 2,
        device_time_us: 3,
        status: StatusFlags::EMPTY,
        streaming: false,
    };
    let mut bytes = bytes_of(&Frame::new(0, Message::HeartbeatReply(reply)));
    let field = 8 + 20;
    bytes[field] = 2;
    let crc_at = bytes.len() - 2;
    let crc = crc::Crc::<u16>::new(&crc::CRC_16_IBM_3740).checksum(&bytes[..crc_at]);
    bytes[crc_at..].copy_from_slice(&crc.to_le_bytes());
    let mut d = HostDecoder::new();
    assert_eq!(
        drain(&mut d, &bytes),
        [Event::Error(DecodeError::InvalidField {
            msg_type: 0x84,
            field: "streaming"
        })]
    );
}

#[test]
fn encode_buffer_too_small() {
    let frame = block_frame(1);
    let need = frame.encoded_len();
    let mut small = vec![0u8; need - 1];
    assert_eq!(
        encode(&frame, &mut small),
        Err(EncodeError::BufferTooSmall {
            needed: need,
            available: need - 1
        })
    );
    let mut exact = vec![0u8; need];
    assert_eq!(encode(&frame, &mut exact), Ok(need));
    assert_eq!(
        Frame::new(0, Message::Command(Command::StopStreaming)).encode(&mut []),
        Err(EncodeError::BufferTooSmall {
            needed: 10,
            available: 0
        })
    );
}

#[test]
fn largest_frame_fits_max_frame_len() {
    let counts = [0xFFFFu16; firmware_protocol::MAX_COUNTS_PER_BLOCK];
    let block =
        SampleBlock::new(0x0F, 1, u64::MAX, StatusFlags::from_bits(0xFFFF), &counts).unwrap();
    let frame = Frame::new(u16::MAX, Message::SampleBlock(block));
    assert_eq!(frame.encoded_len(), MAX_FRAME_LEN);
    let bytes = bytes_of(&frame);
    let mut d = HostDecoder::new();
    assert_eq!(drain(&mut d, &bytes), [Event::Frame(frame, 0)]);
    assert!(
        firmware_protocol::MAX_HOST_FRAME_LEN
            >= bytes_of(&Frame::new(
                0,
                Message::Command(Command::Heartbeat { host_time_us: 0 })
            ))
            .len()
    );
}

#[test]
fn sequence_gaps_are_visible() {
    let mut stream = Vec::new();
    for seq in [65534u16, 65535, 0, 2] {
        stream.extend(bytes_of(&ack(seq)));
    }
    let mut d = HostDecoder::new();
    let seqs: Vec<u16> = drain(&mut d, &stream)
        .into_iter()
        .filter_map(|e| match e {
            Event::Frame(f, _) => Some(f.seq),
            Event::Error(_) => None,
        })
        .collect();
    let gaps: Vec<u16> = seqs
        .windows(2)
        .map(|w| w[1].wrapping_sub(w[0]) - 1)
        .collect();
    assert_eq!(gaps, [0, 0, 1]);
}
