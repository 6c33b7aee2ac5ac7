//! Status bit flags carried by every sample block and heartbeat reply.
//!
//! Bits 0..=7 describe the device or the block as a whole; bits 8..=11 and
//! 12..=15 are per-channel sensor states (channel 0 in the lowest bit of each
//! nibble), because the displacement laser and the heap gauge fail
//! independently and the host must know which one to distrust.

use core::fmt;
use core::ops::{BitOr, BitOrAssign};

/// A set of status bits (`u16` on the wire, little-endian).
///
/// Unknown bits are kept as received, so that a newer device's flags survive
/// a round trip through an older host; senders of this version set only the
/// bits defined here.
#[derive(Clone, Copy, PartialEq, Eq, Hash, Default)]
pub struct StatusFlags(u16);

impl StatusFlags {
    /// No flag set: everything nominal.
    pub const EMPTY: Self = Self(0);
    /// Samples were lost on the device before this block (ADC/DMA overrun):
    /// the time between the previous block's last sample and this block's
    /// first sample is longer than one sample interval.
    pub const ADC_OVERRUN: Self = Self(1 << 0);
    /// The device time base was adjusted since the previous block, so this
    /// block's timestamp is not continuous with the previous one.
    pub const CLOCK_RESYNC: Self = Self(1 << 1);
    /// Whole blocks were dropped because the serial transmit queue was full
    /// (the host also sees a sequence-number gap).
    pub const TX_DROPPED: Self = Self(1 << 2);
    /// A tare (`Zero` command) was in progress while this block was sampled;
    /// its values are not meaningful.
    pub const TARE_IN_PROGRESS: Self = Self(1 << 3);
    /// First block after `StartStreaming` (or after a sample-rate change).
    pub const STREAM_START: Self = Self(1 << 4);
    /// Mask of all "sensor alarm" bits (one per channel, bits 8..=11).
    pub const SENSOR_ALARM_ANY: Self = Self(0x0F00);
    /// Mask of all "sensor out of range" bits (one per channel, bits 12..=15).
    pub const OUT_OF_RANGE_ANY: Self = Self(0xF000);

    /// Flags from their wire representation; unknown bits are kept.
    pub const fn from_bits(bits: u16) -> Self {
        Self(bits)
    }

    /// Wire representation.
    pub const fn bits(self) -> u16 {
        self.0
    }

    /// The sensor on `channel` raised its alarm output (e.g. the HG-C's
    /// alarm: too little light, unstable reading). Channels at or above
    /// [`MAX_CHANNELS`](crate::MAX_CHANNELS) give [`Self::EMPTY`].
    pub const fn sensor_alarm(channel: u8) -> Self {
        if channel < crate::MAX_CHANNELS {
            Self(1 << (8 + channel))
        } else {
            Self::EMPTY
        }
    }

    /// The sensor on `channel` is out of its measuring range (its analog
    /// output is pinned at a rail), so its counts are clipped. Channels at or
    /// above [`MAX_CHANNELS`](crate::MAX_CHANNELS) give [`Self::EMPTY`].
    pub const fn out_of_range(channel: u8) -> Self {
        if channel < crate::MAX_CHANNELS {
            Self(1 << (12 + channel))
        } else {
            Self::EMPTY
        }
    }

    /// Whether every bit of `other` is set in `self`.
    pub const fn contains(self, other: Self) -> bool {
        self.0 & other.0 == other.0
    }

    /// Whether any bit of `other` is set in `self`.
    pub const fn intersects(self, other: Self) -> bool {
        self.0 & other.0 != 0
    }

    /// Whether no bit is set.
    pub const fn is_empty(self) -> bool {
        self.0 == 0
    }

    /// `self` with the bits of `other` added.
    pub const fn union(self, other: Self) -> Self {
        Self(self.0 | other.0)
    }

    /// `self` with the bits of `other` removed.
    pub const fn difference(self, other: Self) -> Self {
        Self(self.0 & !other.0)
    }
}

impl BitOr for StatusFlags {
    type Output = Self;
    fn bitor(self, rhs: Self) -> Self {
        self.union(rhs)
    }
}

impl BitOrAssign for StatusFlags {
    fn bitor_assign(&mut self, rhs: Self) {
        *self = self.union(rhs);
    }
}

impl fmt::Debug for StatusFlags {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "StatusFlags({:#06x}", self.0)?;
        let named = [
            (Self::ADC_OVERRUN, "ADC_OVERRUN"),
            (Self::CLOCK_RESYNC, "CLOCK_RESYNC"),
            (Self::TX_DROPPED, "TX_DROPPED"),
            (Self::TARE_IN_PROGRESS, "TARE_IN_PROGRESS"),
            (Self::STREAM_START, "STREAM_START"),
        ];
        for (flag, name) in named {
            if self.contains(flag) {
                write!(f, " {name}")?;
            }
        }
        for ch in 0..crate::MAX_CHANNELS {
            if self.contains(Self::sensor_alarm(ch)) {
                write!(f, " SENSOR_ALARM[{ch}]")?;
            }
            if self.contains(Self::out_of_range(ch)) {
                write!(f, " OUT_OF_RANGE[{ch}]")?;
            }
        }
        f.write_str(")")
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn per_channel_bits_do_not_overlap() {
        let mut all = StatusFlags::EMPTY;
        for ch in 0..crate::MAX_CHANNELS {
            assert!(!all.intersects(StatusFlags::sensor_alarm(ch)));
            all |= StatusFlags::sensor_alarm(ch);
            assert!(!all.intersects(StatusFlags::out_of_range(ch)));
            all |= StatusFlags::out_of_range(ch);
        }
        assert_eq!(
            all,
            StatusFlags::SENSOR_ALARM_ANY | StatusFlags::OUT_OF_RANGE_ANY
        );
        assert!(StatusFlags::sensor_alarm(crate::MAX_CHANNELS).is_empty());
    }

    #[test]
    fn set_operations() {
        let f = StatusFlags::ADC_OVERRUN | StatusFlags::out_of_range(1);
        assert_eq!(f.bits(), 0x2001);
        assert!(f.contains(StatusFlags::ADC_OVERRUN));
        assert!(f.intersects(StatusFlags::OUT_OF_RANGE_ANY));
        assert!(!f.intersects(StatusFlags::SENSOR_ALARM_ANY));
        assert_eq!(f.difference(StatusFlags::ADC_OVERRUN).bits(), 0x2000);
    }
}
