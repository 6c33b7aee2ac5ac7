//! Driver errors in the embedded-hal habit: each driver keeps its own detailed error and
//! maps it onto a small shared [`ErrorKind`], so bench logic can decide what to do
//! (retry, reconnect, stop) without knowing which driver failed.

use std::time::Duration;

/// What kind of failure a driver hit; the bench decides its reaction from this alone.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
#[non_exhaustive]
pub enum ErrorKind {
    /// An exchange did not complete within its explicit timeout.
    Timeout,
    /// The port vanished, read end-of-file, or could not be (re)opened.
    Disconnected,
    /// Bytes arrived that do not form a valid frame or answer (CRC, framing, mismatch).
    Protocol,
    /// The device answered and reports a fault of its own.
    DeviceFault,
    /// The request was refused by the lifecycle: e.g. driving a device that is not armed.
    InvalidState,
    /// A setpoint or setting outside what the register map or the device can express.
    OutOfRange,
    /// Anything else.
    Other,
}

/// Error type shared by the device drivers: a kind plus a human-readable context.
#[derive(Debug, thiserror::Error)]
#[error("{device}: {message}")]
pub struct DeviceError {
    kind: ErrorKind,
    device: &'static str,
    message: String,
}

impl DeviceError {
    pub fn new(kind: ErrorKind, device: &'static str, message: impl Into<String>) -> Self {
        Self {
            kind,
            device,
            message: message.into(),
        }
    }

    pub fn timeout(device: &'static str, what: &str, after: Duration) -> Self {
        Self::new(
            ErrorKind::Timeout,
            device,
            format!("{what}: no answer within {} ms", after.as_millis()),
        )
    }

    /// Classifies an I/O error the way a serial line reports a lost peer: EIO, ENXIO,
    /// ENODEV, broken pipe and end-of-file all mean the cable or the device is gone.
    pub fn from_io(device: &'static str, what: &str, err: &std::io::Error) -> Self {
        use std::io::ErrorKind as K;
        let gone = matches!(
            err.kind(),
            K::UnexpectedEof | K::BrokenPipe | K::NotFound | K::ConnectionReset | K::NotConnected
        ) || matches!(err.raw_os_error(), Some(5 | 6 | 19)); // EIO, ENXIO, ENODEV
        let kind = if gone {
            ErrorKind::Disconnected
        } else if err.kind() == K::TimedOut {
            ErrorKind::Timeout
        } else {
            ErrorKind::Other
        };
        Self::new(kind, device, format!("{what}: {err}"))
    }

    pub fn kind(&self) -> ErrorKind {
        self.kind
    }

    pub fn device(&self) -> &'static str {
        self.device
    }
}

/// Like embedded-hal's `Error::kind()`: every driver error can say which kind it is.
pub trait Error: std::error::Error {
    fn kind(&self) -> ErrorKind;
}

impl Error for DeviceError {
    fn kind(&self) -> ErrorKind {
        self.kind
    }
}
