//! Opening serial ports and backing off between reconnect attempts.

use std::time::Duration;

use tokio_serial::{SerialPortBuilderExt, SerialStream};

use super::{regmap, DeviceError};

/// Opens `path` as an async serial port with the given line settings.
pub fn open(
    device: &'static str,
    path: &str,
    baud_rate: u32,
    parity: regmap::Parity,
    stop_bits: u8,
) -> Result<SerialStream, DeviceError> {
    let parity = match parity {
        regmap::Parity::None => tokio_serial::Parity::None,
        regmap::Parity::Even => tokio_serial::Parity::Even,
        regmap::Parity::Odd => tokio_serial::Parity::Odd,
    };
    let stop_bits = if stop_bits == 2 {
        tokio_serial::StopBits::Two
    } else {
        tokio_serial::StopBits::One
    };
    tokio_serial::new(path, baud_rate)
        .parity(parity)
        .stop_bits(stop_bits)
        .data_bits(tokio_serial::DataBits::Eight)
        .open_native_async()
        .map_err(|e| {
            DeviceError::new(
                super::ErrorKind::Disconnected,
                device,
                format!("cannot open {path}: {e}"),
            )
        })
}

/// Exponential backoff between reconnect attempts, capped, with a total budget.
#[derive(Debug, Clone)]
pub struct Backoff {
    next: Duration,
    max: Duration,
}

impl Backoff {
    pub fn new(first: Duration, max: Duration) -> Self {
        Self { next: first, max }
    }

    /// The delay before the next attempt; each call doubles it up to the cap.
    pub fn next_delay(&mut self) -> Duration {
        let d = self.next;
        self.next = (self.next * 2).min(self.max);
        d
    }
}

impl Default for Backoff {
    fn default() -> Self {
        Self::new(Duration::from_millis(20), Duration::from_millis(500))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn backoff_doubles_up_to_the_cap() {
        let mut b = Backoff::new(Duration::from_millis(10), Duration::from_millis(35));
        let got: Vec<u128> = (0..4).map(|_| b.next_delay().as_millis()).collect();
        assert_eq!(got, vec![10, 20, 35, 35]);
    }
}
