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
    /// The sensor on `channel` (0 the laser, 1 the heap gauge) raises its alarm output
    /// for `for_ms` (gateway only).
    SensorAlarm {
        #[serde(default)]
        channel: u8,
        for_ms: u64,
    },
}

impl Fault {
    pub fn duration(ms: u64) -> Duration {
        Duration::from_millis(ms)
    }

    /// Parses the CLI form: `disconnect:300`, `garbage:40`, `crc`, `stall:200`, `reboot`,
    /// `alarm:100` (the laser's alarm), `gauge-alarm:100` (the heap gauge's).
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
            "alarm" => Fault::SensorAlarm {
                channel: 0,
                for_ms: num("ms")?,
            },
            "gauge-alarm" => Fault::SensorAlarm {
                channel: 1,
                for_ms: num("ms")?,
            },
            _ => {
                return Err(format!(
                "unknown fault `{name}` (expected disconnect, garbage, crc, stall, reboot, alarm, gauge-alarm)"
            ))
            }
        })
    }

    /// Whether `device` can have this fault: sensor alarms come from the gateway's sensors.
    pub fn applies_to(&self, device: FakeDevice) -> bool {
        !matches!(
            (self, device),
            (Fault::SensorAlarm { .. }, FakeDevice::Exciter)
        )
    }
}

/// Which fake device a fault goes to.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum FakeDevice {
    Exciter,
    Gateway,
}

/// The latest time a fault may be scheduled at: a day.
pub const MAX_FAULT_TIME_S: f64 = 86_400.0;

/// A fault to inject `at_s` seconds after the fake devices start.
#[derive(Debug, Clone, PartialEq)]
pub struct ScheduledFault {
    pub device: FakeDevice,
    pub fault: Fault,
    pub at_s: f64,
}

impl ScheduledFault {
    /// Parses `DEVICE:FAULT@SECONDS`, e.g. `gateway:garbage:40@3`; refuses a time that is
    /// not a finite number in [0, a day] and a fault the device cannot have.
    pub fn parse(s: &str) -> Result<Self, String> {
        let (spec, at) = s
            .rsplit_once('@')
            .ok_or_else(|| format!("--fault `{s}`: missing @SECONDS"))?;
        let at_s: f64 = at
            .trim()
            .parse()
            .map_err(|e| format!("--fault `{s}`: time `{at}`: {e}"))?;
        if !(at_s.is_finite() && (0.0..=MAX_FAULT_TIME_S).contains(&at_s)) {
            return Err(format!(
                "--fault `{s}`: time `{at}` must be a number of seconds in [0, {MAX_FAULT_TIME_S}]"
            ));
        }
        let (dev, fault) = spec
            .split_once(':')
            .ok_or_else(|| format!("--fault `{s}`: expected DEVICE:FAULT@SECONDS"))?;
        let device = match dev {
            "gateway" => FakeDevice::Gateway,
            "exciter" => FakeDevice::Exciter,
            other => {
                return Err(format!(
                    "--fault `{s}`: unknown device `{other}` (exciter or gateway)"
                ))
            }
        };
        let fault = Fault::parse(fault).map_err(|e| format!("--fault `{s}`: {e}"))?;
        if !fault.applies_to(device) {
            return Err(format!(
                "--fault `{s}`: the exciter's box has no sensor alarm (alarm and gauge-alarm are gateway faults)"
            ));
        }
        Ok(Self {
            device,
            fault,
            at_s,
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
        assert_eq!(
            Fault::parse("gauge-alarm:50"),
            Ok(Fault::SensorAlarm {
                channel: 1,
                for_ms: 50
            })
        );
    }

    #[test]
    fn a_schedule_refuses_times_that_are_not_times_and_faults_a_device_cannot_have() {
        let ok = ScheduledFault::parse("gateway:crc@2.5").expect("valid");
        assert_eq!(ok.device, FakeDevice::Gateway);
        assert_eq!(ok.fault, Fault::CorruptCrc);
        assert_eq!(ok.at_s, 2.5);
        for bad in ["-1", "nan", "inf", "-inf", "1e30", "NaN", "x"] {
            let e = ScheduledFault::parse(&format!("gateway:crc@{bad}")).expect_err(bad);
            assert!(e.contains("time"), "{bad}: {e}");
        }
        let e = ScheduledFault::parse("exciter:alarm:300@1").expect_err("no alarm on the box");
        assert!(e.contains("exciter") && e.contains("gateway fault"), "{e}");
        assert!(ScheduledFault::parse("exciter:gauge-alarm:300@1").is_err());
        assert!(ScheduledFault::parse("gateway:alarm:300@1").is_ok());
        assert!(ScheduledFault::parse("hub:crc@1")
            .expect_err("device")
            .contains("unknown device"));
    }
}
