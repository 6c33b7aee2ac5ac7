//! Frame envelope: sync word, header, CRC, and the encoder.
//!
//! Every frame, in both directions, is
//! `SYNC (2) | version (1) | type (1) | seq (2) | len (2) | payload (len) | CRC (2)`,
//! all multi-byte fields little-endian. The CRC is CRC-16/IBM-3740 (also
//! known as CRC-16/CCITT-FALSE) over every byte before it, sync word included.
//! The byte-level spec with worked examples is the crate's `README.md`.

use crate::error::EncodeError;
use crate::message::Message;
use crate::PROTOCOL_VERSION;

/// The two bytes that start every frame.
///
/// Chosen so that it cannot occur inside a stream of little-endian 12- or
/// 14-bit ADC counts (their high byte is at most 0x3F), which makes false
/// sync hits inside sample blocks rare; the decoder copes with them anyway.
pub const SYNC: [u8; 2] = [0xA5, 0x5A];

/// Bytes before the payload: sync (2), version, type, seq (2), len (2).
pub const HEADER_LEN: usize = 8;

/// Bytes of the trailing CRC.
pub const CRC_LEN: usize = 2;

/// Header plus CRC: the length of a frame with an empty payload.
pub const FRAME_OVERHEAD: usize = HEADER_LEN + CRC_LEN;

/// The CRC of the protocol: width 16, poly 0x1021, init 0xFFFF, not
/// reflected, xorout 0, check value 0x29B1.
const CRC16: crc::Crc<u16> = crc::Crc::<u16>::new(&crc::CRC_16_IBM_3740);

/// CRC-16/IBM-3740 of `bytes`.
pub(crate) fn crc16(bytes: &[u8]) -> u16 {
    CRC16.checksum(bytes)
}

/// One frame as seen by the application: the header fields that matter to it
/// plus the decoded message.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Frame {
    /// Protocol version byte of the header. Always [`PROTOCOL_VERSION`] on
    /// frames the decoder returns, except for the version-frozen handshake
    /// messages (`Hello`, `HelloAck`, `Nack`), which are decoded whatever the
    /// version so that a mismatch can be negotiated.
    pub version: u8,
    /// Sender's sequence number: +1 (wrapping) per frame the sender sends.
    pub seq: u16,
    /// The message.
    pub message: Message,
}

impl Frame {
    /// A frame of the current [`PROTOCOL_VERSION`].
    pub const fn new(seq: u16, message: Message) -> Self {
        Self {
            version: PROTOCOL_VERSION,
            seq,
            message,
        }
    }

    /// Total encoded length in bytes, header and CRC included.
    pub fn encoded_len(&self) -> usize {
        FRAME_OVERHEAD + self.message.payload_len()
    }

    /// Same as [`encode`].
    pub fn encode(&self, out: &mut [u8]) -> Result<usize, EncodeError> {
        encode(self, out)
    }
}

/// Encodes `frame` into the start of `out` and returns the number of bytes
/// written. Nothing is allocated; a buffer of [`MAX_FRAME_LEN`](crate::MAX_FRAME_LEN)
/// bytes fits every frame.
///
/// # Errors
/// [`EncodeError::BufferTooSmall`] if `out` is shorter than the frame; `out`
/// is then left untouched.
pub fn encode(frame: &Frame, out: &mut [u8]) -> Result<usize, EncodeError> {
    let payload_len = frame.message.payload_len();
    let total = FRAME_OVERHEAD + payload_len;
    let available = out.len();
    let Some(out) = out.get_mut(..total) else {
        return Err(EncodeError::BufferTooSmall {
            needed: total,
            available,
        });
    };
    let (body, crc_bytes) = out.split_at_mut(HEADER_LEN + payload_len);
    let (head, payload) = body.split_at_mut(HEADER_LEN);
    // payload_len <= MAX_PAYLOAD_LEN, so it always fits the u16 field.
    let len_field = u16::try_from(payload_len).unwrap_or(u16::MAX);
    head[0] = SYNC[0];
    head[1] = SYNC[1];
    head[2] = frame.version;
    head[3] = frame.message.msg_type();
    head[4..6].copy_from_slice(&frame.seq.to_le_bytes());
    head[6..8].copy_from_slice(&len_field.to_le_bytes());
    frame.message.write_payload(payload);
    let crc = crc16(body);
    crc_bytes.copy_from_slice(&crc.to_le_bytes());
    Ok(total)
}

/// Header fields of a candidate frame, before its CRC has been checked.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) struct Header {
    pub version: u8,
    pub msg_type: u8,
    pub seq: u16,
    pub len: u16,
}

impl Header {
    /// Reads the header from the first [`HEADER_LEN`] bytes; the caller has
    /// already matched the sync word.
    pub fn parse(bytes: &[u8; HEADER_LEN]) -> Self {
        Self {
            version: bytes[2],
            msg_type: bytes[3],
            seq: u16::from_le_bytes([bytes[4], bytes[5]]),
            len: u16::from_le_bytes([bytes[6], bytes[7]]),
        }
    }

    /// Total frame length this header announces.
    pub fn frame_len(&self) -> usize {
        FRAME_OVERHEAD + usize::from(self.len)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::Command;

    #[test]
    fn crc_is_ccitt_false() {
        assert_eq!(crc16(b"123456789"), 0x29B1);
    }

    #[test]
    fn buffer_too_small_leaves_output_untouched() {
        let frame = Frame::new(1, Message::Command(Command::StopStreaming));
        let mut out = [0xEE_u8; FRAME_OVERHEAD - 1];
        assert_eq!(
            encode(&frame, &mut out),
            Err(EncodeError::BufferTooSmall {
                needed: FRAME_OVERHEAD,
                available: FRAME_OVERHEAD - 1
            })
        );
        assert!(out.iter().all(|&b| b == 0xEE));
    }

    #[test]
    fn header_round_trip() {
        let frame = Frame::new(
            0x1234,
            Message::Command(Command::SetSampleRate { hz: 2000 }),
        );
        let mut out = [0u8; 32];
        let n = encode(&frame, &mut out).unwrap_or(0);
        assert_eq!(n, frame.encoded_len());
        let mut head = [0u8; HEADER_LEN];
        head.copy_from_slice(&out[..HEADER_LEN]);
        let h = Header::parse(&head);
        assert_eq!(h.version, PROTOCOL_VERSION);
        assert_eq!(h.seq, 0x1234);
        assert_eq!(h.len, 4);
        assert_eq!(h.frame_len(), n);
    }
}
