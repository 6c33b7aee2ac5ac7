//! Faults that can be injected into a simulated device, each as it would appear on the
//! wire or at the device, never by bending the host's code.

use std::time::Duration;

use serde::{Deserialize, Serialize};

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "snake_case", deny_unknown_fields)]
pub enum Fault {
    /// The line goes away (the host reads EIO) and comes back after `for_ms`.
    Disconnect { for_ms: u64 },
    /// `bytes` random bytes are written before the next frame.
    Garbage { bytes: usize },
    /// The next frame goes out with a corrupted checksum.
    CorruptCrc,
    /// The device says nothing (and hears nothing) for `for_ms`.
    Stall { for_ms: u64 },
    /// The device restarts: power-on state, silent while it boots.
    Reboot,
    /// The sensor raises its alarm output for `for_ms` (gateway only).
    SensorAlarm { for_ms: u64 },
}

impl Fault {
    pub fn duration(ms: u64) -> Duration {
        Duration::from_millis(ms)
    }

    /// Parses the CLI form: `disconnect:300`, `garbage:40`, `crc`, `stall:200`, `reboot`,
    /// `alarm:100`.
    pub fn parse(s: &str) -> Result<Self, String> {
        let (name, arg) = match s.split_once(':') {
            Some((n, a)) => (n, Some(a)),
            None => (s, None),
        };
        let num = |what: &str| -> Result<u64, String> {
            arg.ok_or_else(|| format!("fault `{s}`: `{name}` needs :{what}"))?
                .parse::<u64>()
                .map_err(|e| format!("fault `{s}`: {what}: {e}"))
        };
        Ok(match name {
            "disconnect" => Fault::Disconnect { for_ms: num("ms")? },
            "garbage" => Fault::Garbage {
                bytes: num("bytes")? as usize,
            },
            "crc" => Fault::CorruptCrc,
            "stall" => Fault::Stall { for_ms: num("ms")? },
            "reboot" => Fault::Reboot,
            "alarm" => Fault::SensorAlarm { for_ms: num("ms")? },
            _ => {
                return Err(format!(
                "unknown fault `{name}` (expected disconnect, garbage, crc, stall, reboot, alarm)"
            ))
            }
        })
    }
}

/// A small deterministic PRNG (splitmix64) so that simulated noise and garbage are
/// reproducible from a seed.
#[derive(Debug, Clone)]
pub struct Rng(u64);

impl Rng {
    pub fn new(seed: u64) -> Self {
        Self(seed)
    }

    pub fn next_u64(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^ (z >> 31)
    }

    /// Uniform in [0, 1).
    pub fn uniform(&mut self) -> f64 {
        (self.next_u64() >> 11) as f64 / (1u64 << 53) as f64
    }

    /// Standard normal (Box–Muller).
    pub fn normal(&mut self) -> f64 {
        let u1 = self.uniform().max(1e-300);
        let u2 = self.uniform();
        (-2.0 * u1.ln()).sqrt() * (2.0 * std::f64::consts::PI * u2).cos()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn cli_forms_parse_and_bad_ones_say_why() {
        assert_eq!(
            Fault::parse("disconnect:300"),
            Ok(Fault::Disconnect { for_ms: 300 })
        );
        assert_eq!(Fault::parse("crc"), Ok(Fault::CorruptCrc));
        assert!(Fault::parse("stall")
            .expect_err("needs ms")
            .contains("needs :ms"));
        assert!(Fault::parse("melt")
            .expect_err("unknown")
            .contains("unknown fault"));
    }
}
