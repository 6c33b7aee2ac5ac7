//! A complete simulated bench in this process: the box and the gateway on pty pairs,
//! with links in a folder, and a bench config pointing the host at them.

use std::path::{Path, PathBuf};

use super::config::{Bench, BenchConfig, ExciterPort, GatewayConfig};
use crate::devices::regmap::RegisterMap;
use crate::devices::sim::exciter_box::{self, BoxHandle};
use crate::devices::sim::gateway::{self, GatewayHandle, GatewaySetup, HEAP_EMPTY_MM};
use crate::devices::sim::truth::{Harmonic, HeapTruth, MotionTruth, SimpleHeap};
use crate::devices::sim::{PortSpec, SimPort};

/// What the simulated devices are made of.
pub struct SimOptions {
    pub motion: Box<dyn MotionTruth>,
    pub heap: Box<dyn HeapTruth>,
    pub seed: u64,
}

impl Default for SimOptions {
    fn default() -> Self {
        Self {
            motion: Box::new(Harmonic::new(0.02, 0.01)),
            heap: Box::new(SimpleHeap::new(2.0, 10.0, 0.2)),
            seed: 1,
        }
    }
}

pub struct SimBench {
    pub exciter: BoxHandle,
    pub gateway: GatewayHandle,
    pub exciter_path: PathBuf,
    pub gateway_path: PathBuf,
}

/// Starts both simulated devices; `link_dir` receives the `hev50` and `gateway` links.
/// `exciter_port`/`gateway_port` name existing serial devices to use instead of ptys.
pub fn spawn(
    map: &RegisterMap,
    link_dir: &Path,
    exciter_port: Option<String>,
    gateway_port: Option<String>,
    opts: SimOptions,
) -> std::io::Result<SimBench> {
    std::fs::create_dir_all(link_dir)?;
    let spec = |given: Option<String>, name: &str, baud| match given {
        Some(path) => PortSpec::Path {
            path,
            baud_rate: baud,
        },
        None => PortSpec::Pty {
            link: Some(link_dir.join(name)),
        },
    };
    let ex_port = SimPort::open(spec(exciter_port, "hev50", map.serial.baud_rate))?;
    let gw_port = SimPort::open(spec(gateway_port, "gateway", 921_600))?;
    let (exciter_path, gateway_path) = (
        PathBuf::from(ex_port.host_path()),
        PathBuf::from(gw_port.host_path()),
    );
    let exciter = exciter_box::spawn(ex_port, map.clone())?;
    let gateway = gateway::spawn(
        gw_port,
        GatewaySetup {
            motion: opts.motion,
            heap: opts.heap,
            drive: exciter.shared_state(),
            seed: opts.seed,
        },
    );
    Ok(SimBench {
        exciter,
        gateway,
        exciter_path,
        gateway_path,
    })
}

impl SimBench {
    /// The bench config a host uses to reach these devices, with the given limits.
    pub fn bench(&self, template: &Bench) -> Bench {
        let mut config: BenchConfig = template.config.clone();
        config.exciter = ExciterPort {
            port: self.exciter_path.display().to_string(),
        };
        config.gateway = GatewayConfig {
            port: self.gateway_path.display().to_string(),
            heap_empty_reading_mm: HEAP_EMPTY_MM,
            ..config.gateway
        };
        Bench {
            config,
            map: template.map.clone(),
        }
    }
}
