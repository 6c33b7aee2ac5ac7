//! The lab notebook's part of each `run.toml`: the sensors' response and scalings from the
//! device map, the limits in force, the devices' identities from their handshakes, and
//! the run's place in its recipe.

use firmware_protocol::DeviceInfo;

use super::config::{Bench, Recipe, Setpoint};
use crate::devices::hev50::BoxIdentity;
use crate::devices::sensors::{GAUGE_CHANNEL, LASER_CHANNEL};
use crate::record::run_toml::{
    ChannelScaling, Devices, Drive, ExciterIdentity, GatewayIdentity, GaugeScaling,
    ProcedureRecord, RunInfo, Scaling, Sensor,
};
use crate::record::RunToml;

/// The devices as they identified themselves when the recipe connected.
#[derive(Debug, Clone, Default)]
pub struct Identities {
    pub exciter_port: String,
    pub exciter: Option<BoxIdentity>,
    pub gateway_port: String,
    pub gateway: Option<DeviceInfo>,
}

impl Identities {
    pub fn record(&self) -> Devices {
        Devices {
            exciter: self.exciter.as_ref().map(|b| ExciterIdentity {
                port: self.exciter_port.clone(),
                firmware: b.firmware.clone(),
                device_id: b.device_id.map(u32::from),
            }),
            gateway: self.gateway.as_ref().map(|i| GatewayIdentity {
                port: self.gateway_port.clone(),
                firmware: format!(
                    "{}.{}.{}",
                    i.firmware_version[0], i.firmware_version[1], i.firmware_version[2]
                ),
                device_id: i.device_id,
                protocol_version: i.protocol_version,
                channel_count: i.channel_count,
                adc_bits: i.adc_bits,
                full_scale_mv: i.full_scale_mv,
                max_sample_rate_hz: i.max_sample_rate_hz,
            }),
        }
    }
}

/// The machine's name, as the kernel has it.
pub fn host_name() -> String {
    std::fs::read_to_string("/proc/sys/kernel/hostname")
        .or_else(|_| std::fs::read_to_string("/etc/hostname"))
        .map(|s| s.trim().to_string())
        .ok()
        .filter(|s| !s.is_empty())
        .or_else(|| std::env::var("HOSTNAME").ok())
        .unwrap_or_else(|| "unknown".into())
}

/// A setpoint's `run.toml` before it runs: everything but the start time and the heap
/// gauge's reading at rest (the setpoint measures those).
pub fn run_toml(
    bench: &Bench,
    recipe: &Recipe,
    recipe_path: &str,
    index: usize,
    sp: &Setpoint,
    silo_emptied: bool,
    ids: &Identities,
) -> RunToml {
    let mut r = RunToml::new(
        RunInfo {
            id: sp.run_id(&recipe.id_prefix),
            notes: recipe.notes.clone(),
        },
        Drive {
            amplitude_mm: sp.amplitude_mm,
            frequency_hz: sp.frequency_hz,
        },
        recipe.trough.clone(),
        recipe.fill.clone(),
        recipe.silo.clone(),
    );
    let laser = &bench.config.laser;
    let gauge = bench.config.heap_gauge.as_ref();
    r.sensor = Some(Sensor {
        displacement_time_constant_s: laser.response_time_constant_s,
        displacement_gain: laser.gain,
        heap_interval_s: gauge.map_or(0.0, |g| g.interval_s()),
    });
    let (bits, fs) = ids
        .gateway
        .as_ref()
        .map_or((12, 5.0), |i| (i.adc_bits, i.full_scale_volts()));
    let range = |c: firmware_protocol::Calibration| {
        let (lo, hi) = c.range_mm();
        [f64::from(lo), f64::from(hi)]
    };
    r.scaling = Some(Scaling {
        sample_rate_hz: bench.config.gateway.sample_rate_hz,
        laser: ChannelScaling {
            model: laser.model.clone(),
            channel: LASER_CHANNEL,
            mm_per_volt: laser.mm_per_volt,
            centre_volts: laser.centre_volts,
            range_mm: range(laser.calibration(bits, fs)),
        },
        heap_gauge: gauge.map(|g| {
            let [lo, hi] = range(g.calibration(bits, fs));
            GaugeScaling {
                model: g.model.clone(),
                channel: GAUGE_CHANNEL,
                mm_per_volt: g.mm_per_volt,
                centre_volts: g.centre_volts,
                empty_reading_mm: g.empty_reading_mm,
                configured_empty_reading_mm: g.empty_reading_mm,
                height_range_mm: [g.height_mm(hi), g.height_mm(lo)],
            }
        }),
    });
    r.limits = Some(bench.config.limits.clone());
    r.devices = Some(ids.record());
    r.procedure = Some(ProcedureRecord {
        recipe: recipe_path.to_string(),
        setpoint: index as u32 + 1,
        setpoints: recipe.setpoints.len() as u32,
        silo_emptied_before: silo_emptied,
    });
    r
}
