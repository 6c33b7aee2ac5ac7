//! Stable-Rust stand-in for the fuzz target: the same invariants
//! (`tests/support`) over a few hundred thousand deterministic pseudo-random
//! and mutated inputs, so every `cargo test` exercises them.
#![allow(clippy::unwrap_used)]

mod support;

use firmware_protocol::{
    encode, Command, DeviceInfo, Frame, HeartbeatReply, Message, NackReason, SampleBlock,
    StatusFlags, MAX_CHANNELS, MAX_FRAME_LEN, MAX_SAMPLES_PER_BLOCK,
};

/// SplitMix64: tiny, deterministic, good enough to drive test inputs.
struct Rng(u64);

impl Rng {
    fn next(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^ (z >> 31)
    }
    fn below(&mut self, n: usize) -> usize {
        (self.next() % n as u64) as usize
    }
    fn byte(&mut self) -> u8 {
        self.next() as u8
    }
}

/// A random valid frame of any message type.
fn random_frame(rng: &mut Rng) -> Frame {
    let message = match rng.below(11) {
        0 => Message::Hello {
            protocol_version: rng.byte(),
        },
        1 => Message::Command(Command::StartStreaming {
            channel_mask: rng.byte(),
        }),
        2 => Message::Command(Command::StopStreaming),
        3 => Message::Command(Command::SetSampleRate {
            hz: rng.next() as u32,
        }),
        4 => Message::Command(Command::Zero {
            channel: rng.byte(),
        }),
        5 => Message::Command(Command::Heartbeat {
            host_time_us: rng.next(),
        }),
        6 => Message::HelloAck(DeviceInfo {
            protocol_version: rng.byte(),
            firmware_version: [rng.byte(), rng.byte(), rng.byte()],
            device_id: rng.next() as u32,
            channel_count: rng.byte(),
            adc_bits: rng.byte(),
            full_scale_mv: rng.next() as u16,
            max_sample_rate_hz: rng.next() as u32,
        }),
        7 => Message::Ack {
            in_reply_to: rng.next() as u16,
        },
        8 => Message::Nack {
            in_reply_to: rng.next() as u16,
            reason: NackReason::from_code(1 + rng.below(8) as u8).unwrap(),
        },
        9 => Message::HeartbeatReply(HeartbeatReply {
            in_reply_to: rng.next() as u16,
            host_time_us: rng.next(),
            device_time_us: rng.next(),
            status: StatusFlags::from_bits(rng.next() as u16),
            streaming: rng.below(2) == 1,
        }),
        _ => {
            let mask = 1 + rng.below((1 << MAX_CHANNELS) - 1) as u8;
            let scans = 1 + rng.below(MAX_SAMPLES_PER_BLOCK);
            // Small blocks most of the time keep the test fast.
            let scans = if rng.below(4) == 0 {
                scans
            } else {
                scans % 8 + 1
            };
            let counts: Vec<u16> = (0..scans * mask.count_ones() as usize)
                .map(|_| rng.next() as u16 & 0x0FFF)
                .collect();
            let block = SampleBlock::new(
                mask,
                rng.next() as u32,
                rng.next(),
                StatusFlags::from_bits(rng.next() as u16),
                &counts,
            )
            .unwrap();
            Message::SampleBlock(block)
        }
    };
    Frame::new(rng.next() as u16, message)
}

fn encoded(frame: &Frame) -> Vec<u8> {
    let mut buf = [0u8; MAX_FRAME_LEN];
    let n = encode(frame, &mut buf).unwrap();
    buf[..n].to_vec()
}

/// A stream of a few valid frames with garbage and damage mixed in.
fn mutated_stream(rng: &mut Rng) -> Vec<u8> {
    let mut s = Vec::new();
    for _ in 0..1 + rng.below(4) {
        if rng.below(3) == 0 {
            for _ in 0..rng.below(12) {
                s.push(if rng.below(4) == 0 { 0xA5 } else { rng.byte() });
            }
        }
        s.extend(encoded(&random_frame(rng)));
    }
    for _ in 0..rng.below(4) {
        if s.is_empty() {
            break;
        }
        let at = rng.below(s.len());
        match rng.below(5) {
            0 => s[at] ^= 1 << rng.below(8),
            1 => s[at] = rng.byte(),
            2 => {
                s.remove(at);
            }
            3 => s.insert(at, rng.byte()),
            _ => s.truncate(at),
        }
    }
    s
}

fn random_chunks(rng: &mut Rng) -> Vec<usize> {
    (0..1 + rng.below(4))
        .map(|_| match rng.below(4) {
            0 => 1,
            1 => rng.below(8),
            _ => 1 + rng.below(64),
        })
        .collect()
}

#[test]
fn every_valid_frame_round_trips() {
    let mut rng = Rng(1);
    for _ in 0..50_000 {
        let frame = random_frame(&mut rng);
        let bytes = encoded(&frame);
        let events = support::check_stream(&bytes, &[bytes.len()]);
        assert_eq!(
            events,
            [support::Event::Frame { frame, skipped: 0 }],
            "{bytes:02X?}"
        );
    }
}

#[test]
fn mutated_streams_keep_the_invariants() {
    let mut rng = Rng(2);
    for _ in 0..150_000 {
        let stream = mutated_stream(&mut rng);
        let chunks = random_chunks(&mut rng);
        support::check_chunking_independent(&stream, &chunks);
    }
}

#[test]
fn random_bytes_keep_the_invariants() {
    let mut rng = Rng(3);
    for _ in 0..100_000 {
        let len = rng.below(300);
        // Bias towards sync bytes so that random headers get parsed.
        let stream: Vec<u8> = (0..len)
            .map(|_| match rng.below(8) {
                0 => 0xA5,
                1 => 0x5A,
                2 => 0x01,
                _ => rng.byte(),
            })
            .collect();
        let chunks = random_chunks(&mut rng);
        support::check_chunking_independent(&stream, &chunks);
    }
}
