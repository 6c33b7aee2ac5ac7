//! The control box's Modbus register map, read from `configs/devices/hev50.toml`.
//!
//! The map is data so that a lab adapts the tool to its own box by editing a file; both
//! the host driver and the simulated box are driven by the same map.

use std::path::Path;

use serde::{Deserialize, Serialize};

use super::config::{check_range, load_toml, parse_toml, ConfigError};

/// Which Modbus table a register lives in.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Deserialize, Serialize)]
#[serde(rename_all = "lowercase")]
pub enum Table {
    /// Read/write: function codes 3, 6 and 16.
    Holding,
    /// Read-only: function code 4.
    Input,
}

#[derive(Debug, Clone, Copy, PartialEq, Eq, Deserialize, Serialize)]
#[serde(rename_all = "lowercase")]
pub enum Parity {
    None,
    Even,
    Odd,
}

#[derive(Debug, Clone, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct SerialSettings {
    pub baud_rate: u32,
    pub parity: Parity,
    pub stop_bits: u8,
    pub slave_id: u8,
    pub timeout_ms: u64,
}

/// A register holding a scaled value: `value_in_unit = raw * scale`.
#[derive(Debug, Clone, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct ValueRegister {
    pub address: u16,
    pub table: Table,
    pub scale: f64,
    pub unit: String,
}

/// A register holding a plain code (no scaling).
#[derive(Debug, Clone, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct CodeRegister {
    pub address: u16,
    pub table: Table,
}

/// The run/stop command: a holding register written with one of two values.
#[derive(Debug, Clone, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct RunRegister {
    pub address: u16,
    pub run_value: u16,
    pub stop_value: u16,
}

/// The status word and the meaning of its bits.
#[derive(Debug, Clone, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct StatusRegister {
    pub address: u16,
    pub table: Table,
    pub driving_bit: u8,
    pub fault_bit: u8,
    pub watchdog_bit: u8,
}

#[derive(Debug, Clone, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct RegisterMap {
    pub serial: SerialSettings,
    pub frequency_setpoint: ValueRegister,
    pub amplitude_setpoint: ValueRegister,
    pub run: RunRegister,
    pub watchdog_timeout: ValueRegister,
    pub status: StatusRegister,
    pub fault_code: CodeRegister,
    pub drive_current: ValueRegister,
    /// The box's firmware version, high byte major, low byte minor (optional: not every
    /// box has one).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub firmware_version: Option<CodeRegister>,
    /// The box's serial number or device id (optional).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub device_id: Option<CodeRegister>,
}

/// The register map shipped in `configs/devices/hev50.toml`, for the simulated box and tests.
pub const DEFAULT_MAP_TOML: &str = include_str!("../../configs/devices/hev50.toml");

impl RegisterMap {
    pub fn load(path: &Path) -> Result<Self, ConfigError> {
        let map: Self = load_toml(path)?;
        map.validate(path)?;
        Ok(map)
    }

    pub fn parse(path: &Path, text: &str) -> Result<Self, ConfigError> {
        let map: Self = parse_toml(path, text)?;
        map.validate(path)?;
        Ok(map)
    }

    /// The map shipped with the tool.
    pub fn default_map() -> Result<Self, ConfigError> {
        Self::parse(
            Path::new("configs/devices/hev50.toml (built in)"),
            DEFAULT_MAP_TOML,
        )
    }

    pub fn timeout(&self) -> std::time::Duration {
        std::time::Duration::from_millis(self.serial.timeout_ms)
    }

    fn validate(&self, path: &Path) -> Result<(), ConfigError> {
        let s = &self.serial;
        check_range(
            path,
            "serial.baud_rate",
            f64::from(s.baud_rate),
            300.0,
            4_000_000.0,
        )?;
        if !matches!(s.stop_bits, 1 | 2) {
            return Err(ConfigError::field(
                path,
                "serial.stop_bits",
                "must be 1 or 2",
            ));
        }
        check_range(path, "serial.slave_id", f64::from(s.slave_id), 1.0, 247.0)?;
        check_range(
            path,
            "serial.timeout_ms",
            s.timeout_ms as f64,
            5.0,
            10_000.0,
        )?;

        let values = [
            ("frequency_setpoint", &self.frequency_setpoint, "Hz", true),
            ("amplitude_setpoint", &self.amplitude_setpoint, "mm", true),
            ("watchdog_timeout", &self.watchdog_timeout, "ms", true),
            ("drive_current", &self.drive_current, "A", false),
        ];
        for (name, reg, unit, writable) in values {
            if reg.unit != unit {
                return Err(ConfigError::field(
                    path,
                    format!("{name}.unit"),
                    format!(
                        "is \"{}\" but this register must be in \"{unit}\"",
                        reg.unit
                    ),
                ));
            }
            if !(reg.scale.is_finite() && reg.scale > 0.0) {
                return Err(ConfigError::field(
                    path,
                    format!("{name}.scale"),
                    format!("{} must be a positive finite number", reg.scale),
                ));
            }
            if writable && reg.table != Table::Holding {
                return Err(ConfigError::field(
                    path,
                    format!("{name}.table"),
                    "the host writes this register, so it must be in the \"holding\" table",
                ));
            }
        }
        let st = &self.status;
        for (field, bit) in [
            ("status.driving_bit", st.driving_bit),
            ("status.fault_bit", st.fault_bit),
            ("status.watchdog_bit", st.watchdog_bit),
        ] {
            if bit > 15 {
                return Err(ConfigError::field(
                    path,
                    field,
                    format!("bit {bit} is not in 0..=15"),
                ));
            }
        }
        if st.driving_bit == st.fault_bit
            || st.driving_bit == st.watchdog_bit
            || st.fault_bit == st.watchdog_bit
        {
            return Err(ConfigError::field(
                path,
                "status",
                "the three status bits must differ",
            ));
        }
        if self.run.run_value == self.run.stop_value {
            return Err(ConfigError::field(
                path,
                "run.run_value",
                "must differ from run.stop_value",
            ));
        }
        self.check_overlaps(path)
    }

    /// All registers as (field name, table, address), for overlap checks and the simulator.
    pub fn registers(&self) -> Vec<(&'static str, Table, u16)> {
        let mut regs = vec![
            (
                "frequency_setpoint",
                Table::Holding,
                self.frequency_setpoint.address,
            ),
            (
                "amplitude_setpoint",
                Table::Holding,
                self.amplitude_setpoint.address,
            ),
            ("run", Table::Holding, self.run.address),
            (
                "watchdog_timeout",
                Table::Holding,
                self.watchdog_timeout.address,
            ),
            ("status", self.status.table, self.status.address),
            ("fault_code", self.fault_code.table, self.fault_code.address),
            (
                "drive_current",
                self.drive_current.table,
                self.drive_current.address,
            ),
        ];
        for (name, reg) in [
            ("firmware_version", &self.firmware_version),
            ("device_id", &self.device_id),
        ] {
            if let Some(r) = reg {
                regs.push((name, r.table, r.address));
            }
        }
        regs
    }

    fn check_overlaps(&self, path: &Path) -> Result<(), ConfigError> {
        let regs = self.registers();
        for (i, a) in regs.iter().enumerate() {
            for b in &regs[..i] {
                if a.1 == b.1 && a.2 == b.2 {
                    return Err(ConfigError::field(
                        path,
                        format!("{}.address", a.0),
                        format!(
                            "{} in the {:?} table is already used by `{}`",
                            a.2, a.1, b.0
                        ),
                    ));
                }
            }
        }
        Ok(())
    }
}

impl ValueRegister {
    /// Engineering value to raw register value, refusing what the register cannot hold.
    pub fn encode(&self, field: &str, value: f64) -> Result<u16, String> {
        let raw = (value / self.scale).round();
        if !raw.is_finite() || !(0.0..=f64::from(u16::MAX)).contains(&raw) {
            return Err(format!(
                "{field}: {value} {} does not fit the register (scale {})",
                self.unit, self.scale
            ));
        }
        Ok(raw as u16)
    }

    pub fn decode(&self, raw: u16) -> f64 {
        f64::from(raw) * self.scale
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn shipped_map_is_valid_and_scales_round_trip() {
        let map = RegisterMap::default_map().expect("shipped map");
        let raw = map
            .amplitude_setpoint
            .encode("amplitude_setpoint", 0.3)
            .expect("fits");
        assert_eq!(raw, 300);
        assert!((map.amplitude_setpoint.decode(raw) - 0.3).abs() < 1e-12);
        assert!(map.frequency_setpoint.encode("f", 1e6).is_err());
        assert!(map.frequency_setpoint.encode("f", -1.0).is_err());
    }
}
