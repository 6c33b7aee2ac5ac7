//! Opening serial ports and backing off between reconnect attempts.

use std::time::Duration;

use tokio_serial::{ClearBuffer, SerialPort, SerialPortBuilderExt, SerialStream};

use super::{regmap, DeviceError};

/// Opens `path` as an async serial port with the given line settings, its input queue
/// emptied: bytes that reached the line while no one had it open (a late reply to a
/// request made before a disconnect) would otherwise pass for the answer to the next
/// request, which Modbus RTU cannot tell apart when the two requests are alike.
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
    let cannot = |e: tokio_serial::Error| {
        DeviceError::new(
            super::ErrorKind::Disconnected,
            device,
            format!("cannot open {path}: {e}"),
        )
    };
    let stream = tokio_serial::new(path, baud_rate)
        .parity(parity)
        .stop_bits(stop_bits)
        .data_bits(tokio_serial::DataBits::Eight)
        .open_native_async()
        .map_err(cannot)?;
    stream.clear(ClearBuffer::Input).map_err(cannot)?;
    Ok(stream)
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

    /// A reply that reached the line before the host opened it must not be read as the
    /// answer to the host's next request.
    #[tokio::test]
    async fn bytes_on_the_line_before_opening_are_dropped() {
        use std::io::Write;
        use tokio::io::AsyncReadExt;
        let (mut device, host_end) = serialport::TTYPort::pair().expect("pty pair");
        let path = host_end.name().expect("pty name");
        device.write_all(b"stale").expect("write stale");
        device.flush().expect("flush");
        // Let the line discipline take the bytes before the host opens the port.
        tokio::time::sleep(Duration::from_millis(20)).await;
        let mut host = open("test", &path, 9600, regmap::Parity::None, 1).expect("open");
        drop(host_end);
        device.write_all(b"fresh").expect("write fresh");
        let mut got = [0u8; 16];
        let n = tokio::time::timeout(Duration::from_secs(2), host.read(&mut got))
            .await
            .expect("a reply within 2 s")
            .expect("read");
        assert_eq!(&got[..n], b"fresh");
    }
}
