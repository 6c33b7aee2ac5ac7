//! Sample blocks: the device→host stream of timestamped ADC counts.
//!
//! A block holds `samples_per_channel` scans of the channels in
//! `channel_mask`, interleaved scan by scan (all channels of scan 0 in
//! ascending channel order, then scan 1, ...), which is the order a
//! scanning ADC with DMA produces them in. Storage is a fixed array sized
//! for the worst case so that a block is `Copy` and never allocates.

use core::fmt;

use crate::error::{BlockError, DecodeError};
use crate::status::StatusFlags;
use crate::{MAX_CHANNELS, MAX_SAMPLES_PER_BLOCK};

/// Most ADC counts one block can hold (all channels together).
pub const MAX_COUNTS_PER_BLOCK: usize = MAX_SAMPLES_PER_BLOCK * MAX_CHANNELS as usize;

/// Bytes of the sample-block payload before the counts.
pub(crate) const BLOCK_HEADER_LEN: usize = 16;

/// Largest sample-block payload, which is also the largest payload of all.
pub(crate) const MAX_BLOCK_PAYLOAD_LEN: usize = BLOCK_HEADER_LEN + 2 * MAX_COUNTS_PER_BLOCK;

/// One block of simultaneously sampled ADC counts from one or more channels.
///
/// Built with [`SampleBlock::new`], which enforces the invariants the wire
/// format needs (valid channel mask, 1..=[`MAX_SAMPLES_PER_BLOCK`] scans).
#[derive(Clone, Copy)]
pub struct SampleBlock {
    channel_mask: u8,
    samples_per_channel: u8,
    sample_interval_ns: u32,
    first_sample_us: u64,
    status: StatusFlags,
    counts: [u16; MAX_COUNTS_PER_BLOCK],
}

impl SampleBlock {
    /// A block of the channels in `channel_mask` (bit `i` = channel `i`),
    /// whose first scan was taken at device time `first_sample_us` and whose
    /// scans are `sample_interval_ns` apart. `counts` are interleaved scan by
    /// scan, channels ascending.
    ///
    /// # Errors
    /// [`BlockError`] if the mask is empty or names a channel at or above
    /// [`MAX_CHANNELS`], if `counts` is empty, not a multiple of the channel
    /// count, or longer than [`MAX_SAMPLES_PER_BLOCK`] scans.
    pub fn new(
        channel_mask: u8,
        sample_interval_ns: u32,
        first_sample_us: u64,
        status: StatusFlags,
        counts: &[u16],
    ) -> Result<Self, BlockError> {
        let channels = mask_channel_count(channel_mask)?;
        if counts.is_empty() {
            return Err(BlockError::Empty);
        }
        if counts.len() % channels != 0 {
            return Err(BlockError::Ragged {
                counts: counts.len(),
                channels,
            });
        }
        let per_channel = counts.len() / channels;
        let samples_per_channel = match u8::try_from(per_channel) {
            Ok(n) if per_channel <= MAX_SAMPLES_PER_BLOCK => n,
            _ => return Err(BlockError::TooManySamples { per_channel }),
        };
        let mut block = Self {
            channel_mask,
            samples_per_channel,
            sample_interval_ns,
            first_sample_us,
            status,
            counts: [0; MAX_COUNTS_PER_BLOCK],
        };
        block.counts[..counts.len()].copy_from_slice(counts);
        Ok(block)
    }

    /// Channels present, bit `i` = channel `i`.
    pub const fn channel_mask(&self) -> u8 {
        self.channel_mask
    }

    /// Number of channels present.
    pub const fn channel_count(&self) -> usize {
        self.channel_mask.count_ones() as usize
    }

    /// Channel ids present, ascending (the interleaving order).
    pub fn channels(&self) -> impl Iterator<Item = u8> + '_ {
        (0..MAX_CHANNELS).filter(move |ch| self.channel_mask & (1 << ch) != 0)
    }

    /// Scans in the block (samples per channel), 1..=[`MAX_SAMPLES_PER_BLOCK`].
    pub const fn samples_per_channel(&self) -> usize {
        self.samples_per_channel as usize
    }

    /// Time between consecutive scans, in nanoseconds. This is the interval
    /// the device's timer really produces, which may differ from the rate
    /// requested with `SetSampleRate` by the timer's rounding.
    pub const fn sample_interval_ns(&self) -> u32 {
        self.sample_interval_ns
    }

    /// Device time of the first scan, in µs since device boot.
    pub const fn first_sample_us(&self) -> u64 {
        self.first_sample_us
    }

    /// Device time of scan `index` in ns since device boot (saturating; the
    /// device clock would need 584 years to reach it).
    pub const fn sample_time_ns(&self, index: usize) -> u64 {
        let offset = (index as u64).saturating_mul(self.sample_interval_ns as u64);
        self.first_sample_us
            .saturating_mul(1000)
            .saturating_add(offset)
    }

    /// Status flags of the block.
    pub const fn status(&self) -> StatusFlags {
        self.status
    }

    /// Replaces the status flags (the firmware typically learns of an overrun
    /// after filling the block).
    pub fn set_status(&mut self, status: StatusFlags) {
        self.status = status;
    }

    /// All counts, interleaved scan by scan.
    pub fn counts(&self) -> &[u16] {
        let used = self.samples_per_channel() * self.channel_count();
        self.counts.get(..used).unwrap_or(&[])
    }

    /// The counts of one channel in time order, or `None` if the channel is
    /// not in the block.
    pub fn channel_counts(&self, channel: u8) -> Option<impl Iterator<Item = u16> + '_> {
        if channel >= MAX_CHANNELS || self.channel_mask & (1 << channel) == 0 {
            return None;
        }
        // Position of the channel within a scan = channels below it present.
        let below = (self.channel_mask & ((1u8 << channel) - 1)).count_ones() as usize;
        Some(
            self.counts()
                .iter()
                .skip(below)
                .step_by(self.channel_count())
                .copied(),
        )
    }

    pub(crate) fn payload_len(&self) -> usize {
        BLOCK_HEADER_LEN + 2 * self.counts().len()
    }

    /// Writes the payload; `out` is exactly [`Self::payload_len`] long.
    pub(crate) fn write_payload(&self, out: &mut [u8]) {
        let (head, body) = out.split_at_mut(BLOCK_HEADER_LEN.min(out.len()));
        if head.len() == BLOCK_HEADER_LEN {
            head[0] = self.channel_mask;
            head[1] = self.samples_per_channel;
            head[2..6].copy_from_slice(&self.sample_interval_ns.to_le_bytes());
            head[6..14].copy_from_slice(&self.first_sample_us.to_le_bytes());
            head[14..16].copy_from_slice(&self.status.bits().to_le_bytes());
        }
        for (dst, count) in body.chunks_exact_mut(2).zip(self.counts()) {
            dst.copy_from_slice(&count.to_le_bytes());
        }
    }

    pub(crate) fn read_payload(msg_type: u8, payload: &[u8]) -> Result<Self, DecodeError> {
        let bad_len = DecodeError::BadLength {
            msg_type,
            len: u16::try_from(payload.len()).unwrap_or(u16::MAX),
        };
        let (head, body) = match payload.split_first_chunk::<BLOCK_HEADER_LEN>() {
            Some(split) => split,
            None => return Err(bad_len),
        };
        let invalid = |field| DecodeError::InvalidField { msg_type, field };
        let channel_mask = head[0];
        let channels = mask_channel_count(channel_mask).map_err(|_| invalid("channel_mask"))?;
        let samples_per_channel = head[1];
        if samples_per_channel == 0 || usize::from(samples_per_channel) > MAX_SAMPLES_PER_BLOCK {
            return Err(invalid("samples_per_channel"));
        }
        let n = usize::from(samples_per_channel) * channels;
        if body.len() != 2 * n {
            return Err(bad_len);
        }
        let mut block = Self {
            channel_mask,
            samples_per_channel,
            sample_interval_ns: u32::from_le_bytes([head[2], head[3], head[4], head[5]]),
            first_sample_us: u64::from_le_bytes([
                head[6], head[7], head[8], head[9], head[10], head[11], head[12], head[13],
            ]),
            status: StatusFlags::from_bits(u16::from_le_bytes([head[14], head[15]])),
            counts: [0; MAX_COUNTS_PER_BLOCK],
        };
        for (dst, src) in block.counts.iter_mut().zip(body.chunks_exact(2)) {
            *dst = u16::from_le_bytes([src[0], src[1]]);
        }
        Ok(block)
    }
}

/// Channels in a mask, or why the mask is invalid.
fn mask_channel_count(channel_mask: u8) -> Result<usize, BlockError> {
    let allowed = (1u16 << MAX_CHANNELS) - 1;
    if channel_mask == 0 || u16::from(channel_mask) & !allowed != 0 {
        return Err(BlockError::BadChannelMask(channel_mask));
    }
    Ok(channel_mask.count_ones() as usize)
}

// Only the used part of the count array is data; the tail is storage.
impl PartialEq for SampleBlock {
    fn eq(&self, other: &Self) -> bool {
        self.channel_mask == other.channel_mask
            && self.samples_per_channel == other.samples_per_channel
            && self.sample_interval_ns == other.sample_interval_ns
            && self.first_sample_us == other.first_sample_us
            && self.status == other.status
            && self.counts() == other.counts()
    }
}

impl Eq for SampleBlock {}

impl fmt::Debug for SampleBlock {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.debug_struct("SampleBlock")
            .field("channel_mask", &format_args!("{:#04x}", self.channel_mask))
            .field("samples_per_channel", &self.samples_per_channel)
            .field("sample_interval_ns", &self.sample_interval_ns)
            .field("first_sample_us", &self.first_sample_us)
            .field("status", &self.status)
            .field("counts", &self.counts())
            .finish()
    }
}

#[cfg(test)]
#[allow(clippy::unwrap_used)]
mod tests {
    use super::*;
    use std::vec::Vec;

    #[test]
    fn rejects_bad_shapes() {
        let s = StatusFlags::EMPTY;
        assert_eq!(
            SampleBlock::new(0, 1, 0, s, &[1]),
            Err(BlockError::BadChannelMask(0))
        );
        assert_eq!(
            SampleBlock::new(0x10, 1, 0, s, &[1]),
            Err(BlockError::BadChannelMask(0x10))
        );
        assert_eq!(SampleBlock::new(1, 1, 0, s, &[]), Err(BlockError::Empty));
        assert_eq!(
            SampleBlock::new(0b11, 1, 0, s, &[1, 2, 3]),
            Err(BlockError::Ragged {
                counts: 3,
                channels: 2
            })
        );
        let many = [0u16; MAX_SAMPLES_PER_BLOCK + 1];
        assert_eq!(
            SampleBlock::new(1, 1, 0, s, &many),
            Err(BlockError::TooManySamples {
                per_channel: MAX_SAMPLES_PER_BLOCK + 1
            })
        );
        let full = [7u16; MAX_COUNTS_PER_BLOCK];
        assert!(SampleBlock::new(0x0F, 1, 0, s, &full).is_ok());
    }

    #[test]
    fn deinterleaves_by_channel() {
        // Channels 1 and 3 present: scan k = [ch1, ch3].
        let counts = [10, 30, 11, 31, 12, 32];
        let block = SampleBlock::new(0b1010, 500_000, 10, StatusFlags::EMPTY, &counts).unwrap();
        assert_eq!(block.channels().collect::<Vec<_>>(), [1, 3]);
        let ch1: Vec<u16> = block.channel_counts(1).unwrap().collect();
        assert_eq!(ch1, [10, 11, 12]);
        let ch3: Vec<u16> = block.channel_counts(3).unwrap().collect();
        assert_eq!(ch3, [30, 31, 32]);
        assert!(block.channel_counts(0).is_none());
        assert!(block.channel_counts(9).is_none());
        assert_eq!(block.sample_time_ns(2), 10_000 + 1_000_000);
    }

    #[test]
    fn equality_ignores_unused_storage() {
        let a = SampleBlock::new(1, 1, 0, StatusFlags::EMPTY, &[1, 2]).unwrap();
        let mut b = a;
        b.counts[5] = 99;
        assert_eq!(a, b);
    }
}
