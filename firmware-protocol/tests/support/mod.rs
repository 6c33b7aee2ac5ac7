//! Decoder invariants shared by the stable-Rust robustness test
//! (`tests/robustness.rs`) and the cargo-fuzz target (`fuzz/fuzz_targets/decode.rs`).
#![allow(dead_code, clippy::unwrap_used, clippy::large_enum_variant)]

use firmware_protocol::{encode, DecodeError, Decoder, FeedResult, Frame, MAX_FRAME_LEN};

/// One decoder event, with the input offset at which it completed.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Event {
    Frame { frame: Frame, skipped: usize },
    Error(DecodeError),
}

/// Decodes `stream` fed in pieces of the sizes in `chunks` (cycled; a size
/// of 0 feeds an empty slice) and checks every invariant of the decoder.
/// Returns the events so callers can compare runs. Panics on a violation.
pub fn check_stream(stream: &[u8], chunks: &[usize]) -> Vec<Event> {
    let mut d = Decoder::<MAX_FRAME_LEN>::new();
    let mut events = Vec::new();
    let mut fed = 0usize; // bytes of `stream` handed to the decoder so far
    let mut frame_bytes = 0usize;
    let mut sizes = chunks.iter().copied().cycle();
    let mut pos = 0usize;
    // An all-zero chunk list would never make progress: feed nothing once.
    let only_empty = chunks.iter().all(|&c| c == 0);
    while pos < stream.len() || only_empty {
        let size = sizes.next().unwrap_or(stream.len());
        let end = (pos + size).min(stream.len());
        let mut input = &stream[pos..end];
        pos = end;
        loop {
            let before = input.len();
            match d.feed(input) {
                FeedResult::Consumed => {
                    fed += before;
                    break;
                }
                FeedResult::Frame {
                    frame,
                    skipped,
                    remaining,
                } => {
                    fed += before - remaining.len();
                    input = remaining;
                    let len = check_frame(&frame);
                    // The frame's bytes are exactly the newest consumed bytes
                    // not still buffered, and re-encoding reproduces them.
                    let frame_end = fed - d.buffered();
                    assert!(frame_end >= len);
                    let mut again = [0u8; MAX_FRAME_LEN];
                    let n = encode(&frame, &mut again).unwrap();
                    assert_eq!(&again[..n], &stream[frame_end - len..frame_end]);
                    frame_bytes += len;
                    events.push(Event::Frame { frame, skipped });
                }
                FeedResult::Error { error, remaining } => {
                    fed += before - remaining.len();
                    input = remaining;
                    events.push(Event::Error(error));
                }
            }
        }
        assert!(d.buffered() <= MAX_FRAME_LEN);
        if only_empty {
            break;
        }
    }
    // Every byte fed is in a frame, skipped, or still buffered.
    let stats = d.stats();
    assert_eq!(
        frame_bytes as u64 + stats.bytes_skipped + d.buffered() as u64,
        fed as u64
    );
    assert_eq!(stats.frames as usize, count_frames(&events));
    assert_eq!(stats.errors as usize, events.len() - count_frames(&events));
    events
}

fn count_frames(events: &[Event]) -> usize {
    events
        .iter()
        .filter(|e| matches!(e, Event::Frame { .. }))
        .count()
}

/// A decoded frame re-encodes to bytes that decode, alone, to the same frame.
/// Returns its encoded length.
pub fn check_frame(frame: &Frame) -> usize {
    let mut buf = [0u8; MAX_FRAME_LEN];
    let n = encode(frame, &mut buf).unwrap();
    assert_eq!(n, frame.encoded_len());
    let mut d = Decoder::<MAX_FRAME_LEN>::new();
    match d.feed(&buf[..n]) {
        FeedResult::Frame {
            frame: again,
            skipped: 0,
            remaining: [],
        } => assert_eq!(&again, frame),
        other => panic!("re-encoded frame did not decode alone: {other:?}"),
    }
    assert_eq!(d.feed(&[]), FeedResult::Consumed);
    n
}

/// Checks a stream both in the given chunks and in one piece: the decoder's
/// events must not depend on how the bytes were split.
pub fn check_chunking_independent(stream: &[u8], chunks: &[usize]) {
    let chunked = check_stream(stream, chunks);
    if chunks.iter().all(|&c| c == 0) {
        return;
    }
    let whole = check_stream(stream, &[stream.len().max(1)]);
    assert_eq!(chunked, whole);
}

/// Splits fuzz input into chunk sizes and a byte stream: the first byte `k`
/// (mod 8) says how many chunk-size bytes follow, then the stream.
pub fn split_fuzz_input(data: &[u8]) -> (Vec<usize>, &[u8]) {
    let Some((&k, rest)) = data.split_first() else {
        return (vec![1], &[]);
    };
    let k = usize::from(k % 8).min(rest.len());
    let (sizes, stream) = rest.split_at(k);
    let mut chunks: Vec<usize> = sizes.iter().map(|&s| usize::from(s)).collect();
    if chunks.is_empty() {
        chunks.push(stream.len().max(1));
    }
    (chunks, stream)
}
