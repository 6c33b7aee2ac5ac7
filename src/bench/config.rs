//! The bench's wiring (`configs/devices/bench.toml`) and run recipes
//! (`configs/recipes/*.toml`).

use std::path::{Path, PathBuf};
use std::time::Duration;

use serde::{Deserialize, Serialize};

use crate::devices::config::{check_range, load_toml, ConfigError};
use crate::devices::gateway::GatewaySettings;
use crate::devices::regmap::RegisterMap;
use crate::devices::sensors::{HeapGauge, Laser};
use crate::record::run_toml::{Fill, Silo, Trough};
use crate::safety::Limits;

#[derive(Debug, Clone, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct BenchConfig {
    /// Register map of the control box, relative to this file.
    pub register_map: PathBuf,
    pub exciter: ExciterPort,
    pub gateway: GatewayConfig,
    /// The laser on the trough (gateway channel 0).
    pub laser: Laser,
    /// The heap gauge over the silo (channel 1); absent on a bench without one.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub heap_gauge: Option<HeapGauge>,
    pub limits: Limits,
}

#[derive(Debug, Clone, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct ExciterPort {
    pub port: String,
}

#[derive(Debug, Clone, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct GatewayConfig {
    pub port: String,
    pub baud_rate: u32,
    pub sample_rate_hz: u32,
    pub timeout_ms: u64,
}

/// A loaded bench config with its register map.
#[derive(Debug, Clone)]
pub struct Bench {
    pub config: BenchConfig,
    pub map: RegisterMap,
}

impl Bench {
    pub fn load(path: &Path) -> Result<Self, ConfigError> {
        let config: BenchConfig = load_toml(path)?;
        config
            .limits
            .validate()
            .map_err(|e| ConfigError::field(path, e.field, e.message))?;
        let g = &config.gateway;
        check_range(
            path,
            "gateway.sample_rate_hz",
            f64::from(g.sample_rate_hz),
            100.0,
            100_000.0,
        )?;
        check_range(
            path,
            "gateway.timeout_ms",
            g.timeout_ms as f64,
            5.0,
            10_000.0,
        )?;
        config.laser.validate(path)?;
        if let Some(h) = &config.heap_gauge {
            h.validate(path)?;
        }
        let map_path = path
            .parent()
            .unwrap_or(Path::new("."))
            .join(&config.register_map);
        let map = RegisterMap::load(&map_path)?;
        if config.limits.watchdog_timeout_ms as f64 / map.watchdog_timeout.scale
            > f64::from(u16::MAX)
        {
            return Err(ConfigError::field(
                path,
                "limits.watchdog_timeout_ms",
                "does not fit the box's watchdog register",
            ));
        }
        Ok(Self { config, map })
    }

    pub fn gateway_settings(&self) -> GatewaySettings {
        let g = &self.config.gateway;
        GatewaySettings {
            path: g.port.clone(),
            baud_rate: g.baud_rate,
            sample_rate_hz: g.sample_rate_hz,
            timeout: Duration::from_millis(g.timeout_ms),
            laser: self.config.laser.clone(),
            heap_gauge: self.config.heap_gauge.clone(),
            reconnect_budget: self.config.limits.sample_timeout() / 2,
        }
    }
}

#[derive(Debug, Clone, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct Recipe {
    /// Run ids are `<id_prefix>-A<amplitude>_f<frequency>`.
    pub id_prefix: String,
    #[serde(default)]
    pub notes: String,
    /// What the operator does between setpoints.
    #[serde(default)]
    pub procedure: Procedure,
    #[serde(rename = "setpoint")]
    pub setpoints: Vec<Setpoint>,
    pub trough: Trough,
    pub fill: Fill,
    pub silo: Silo,
}

/// The operator's part of a recipe.
#[derive(Debug, Clone, Default, PartialEq, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct Procedure {
    /// Before each setpoint after the first (and the first one of a resumed recipe) the
    /// host pauses with the drive off until the operator has emptied the silo and poured
    /// the fill again, and confirms. Without it the silo holds the last setpoint's heap.
    #[serde(default)]
    pub empty_silo_between_setpoints: bool,
}

#[derive(Debug, Clone, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct Setpoint {
    pub amplitude_mm: f64,
    pub frequency_hz: f64,
    /// Time recorded at the setpoint, between the end of the ramp up and the ramp down.
    pub duration_s: f64,
}

impl Setpoint {
    pub fn run_id(&self, prefix: &str) -> String {
        format!(
            "{prefix}-A{:.2}_f{:.0}",
            self.amplitude_mm, self.frequency_hz
        )
    }
}

impl Recipe {
    /// Loads a recipe and checks every setpoint against the limits before anything moves.
    pub fn load(path: &Path, limits: &Limits) -> Result<Self, ConfigError> {
        let r: Self = load_toml(path)?;
        if r.setpoints.is_empty() {
            return Err(ConfigError::field(
                path,
                "setpoint",
                "the recipe has no [[setpoint]]",
            ));
        }
        for (i, sp) in r.setpoints.iter().enumerate() {
            check_range(
                path,
                &format!("setpoint[{i}].duration_s"),
                sp.duration_s,
                0.0,
                86_400.0,
            )?;
            limits
                .check(sp.amplitude_mm, sp.frequency_hz)
                .map_err(|e| ConfigError::field(path, format!("setpoint[{i}]"), e.to_string()))?;
        }
        let mut seen = std::collections::HashMap::new();
        for (i, sp) in r.setpoints.iter().enumerate() {
            if let Some(j) = seen.insert(sp.run_id(&r.id_prefix), i) {
                return Err(ConfigError::field(
                    path,
                    format!("setpoint[{i}]"),
                    format!(
                        "gives the run id `{}` of setpoint[{j}]: two records cannot share a folder",
                        sp.run_id(&r.id_prefix)
                    ),
                ));
            }
        }
        Ok(r)
    }
}
