//! A complete simulated bench in this process: the fake box and gateway on pty pairs,
//! with links in a folder (held by a lock file, so a second simulator cannot take the
//! folder over), and a bench config pointing the host at them.

use std::io::Write;
use std::path::{Path, PathBuf};

use super::config::{Bench, BenchConfig, ExciterPort, GatewayConfig};
use crate::devices::fake::exciter_box::{self, BoxHandle};
use crate::devices::fake::gateway::{self, GatewayHandle, GatewaySetup, HEAP_EMPTY_MM};
use crate::devices::fake::truth::{Harmonic, HeapTruth, MotionTruth, SimpleHeap};
use crate::devices::fake::{PortSpec, SimPort};
use crate::devices::sensors::HeapGauge;

/// Height gain of the default heap model, mm/s per unit of Γ − 1.
pub const HEAP_GAIN_MM_PER_S: f64 = 2.0;

/// What the simulated devices are made of.
pub struct SimOptions {
    pub motion: Box<dyn MotionTruth>,
    pub heap: Box<dyn HeapTruth>,
    pub seed: u64,
}

impl Default for SimOptions {
    /// The harmonic trough and a heap model whose fill never runs out.
    fn default() -> Self {
        Self {
            motion: Box::new(Harmonic::new(0.02, 0.01)),
            heap: Box::new(SimpleHeap::new(HEAP_GAIN_MM_PER_S, 10.0, 0.2)),
            seed: 1,
        }
    }
}

impl SimOptions {
    /// The default models with a fill that makes at most `capacity_mm` of heap.
    pub fn with_fill(capacity_mm: f64) -> Self {
        Self {
            heap: Box::new(
                SimpleHeap::new(HEAP_GAIN_MM_PER_S, 10.0, 0.2).with_capacity(capacity_mm),
            ),
            ..Self::default()
        }
    }
}

/// A link folder held by this process: `.lock` holds its pid and goes when it is dropped.
#[derive(Debug)]
pub struct LinkDirLock {
    path: PathBuf,
}

impl LinkDirLock {
    /// Takes `dir`, refusing it while another live process holds it; a lock whose process
    /// is gone is taken over.
    pub fn take(dir: &Path) -> std::io::Result<Self> {
        std::fs::create_dir_all(dir)?;
        let path = dir.join(".lock");
        for _ in 0..2 {
            match std::fs::OpenOptions::new()
                .write(true)
                .create_new(true)
                .open(&path)
            {
                Ok(mut f) => {
                    writeln!(f, "{}", std::process::id())?;
                    return Ok(Self { path });
                }
                Err(e) if e.kind() == std::io::ErrorKind::AlreadyExists => {
                    let holder = std::fs::read_to_string(&path)
                        .ok()
                        .and_then(|s| s.trim().parse::<u32>().ok());
                    match holder {
                        Some(pid) if process_alive(pid) => {
                            return Err(std::io::Error::new(
                                std::io::ErrorKind::AddrInUse,
                                format!(
                                    "{} is in use by simulated devices of process {pid}; stop them or choose another --link-dir",
                                    dir.display()
                                ),
                            ))
                        }
                        _ => std::fs::remove_file(&path)?,
                    }
                }
                Err(e) => return Err(e),
            }
        }
        Err(std::io::Error::other(format!(
            "cannot take {}",
            path.display()
        )))
    }
}

impl Drop for LinkDirLock {
    fn drop(&mut self) {
        let _ = std::fs::remove_file(&self.path);
    }
}

fn process_alive(pid: u32) -> bool {
    if pid == std::process::id() {
        return true;
    }
    let proc = Path::new("/proc");
    // Without /proc (not Linux) a lock is taken to be held.
    !proc.is_dir() || proc.join(pid.to_string()).exists()
}

pub struct SimBench {
    pub exciter: BoxHandle,
    pub gateway: GatewayHandle,
    pub exciter_path: PathBuf,
    pub gateway_path: PathBuf,
    _lock: LinkDirLock,
}

/// The gauge the fake gateway has when the bench config names none.
fn fake_gauge(template: &Bench) -> HeapGauge {
    template.config.heap_gauge.clone().unwrap_or(HeapGauge {
        model: "HG-C1100".into(),
        mm_per_volt: 14.0,
        centre_volts: 2.5,
        empty_reading_mm: HEAP_EMPTY_MM,
        interval_ms: 20,
    })
}

/// Starts both fake devices with the sensors of `template`'s device map; `link_dir`
/// receives the `hev50` and `gateway` links. `exciter_port`/`gateway_port` name existing
/// serial devices to use instead of ptys.
pub fn spawn(
    template: &Bench,
    link_dir: &Path,
    exciter_port: Option<String>,
    gateway_port: Option<String>,
    opts: SimOptions,
) -> std::io::Result<SimBench> {
    let lock = LinkDirLock::take(link_dir)?;
    let map = &template.map;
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
            laser: template.config.laser.clone(),
            gauge: fake_gauge(template),
        },
    );
    Ok(SimBench {
        exciter,
        gateway,
        exciter_path,
        gateway_path,
        _lock: lock,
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
            ..config.gateway
        };
        if let Some(g) = config.heap_gauge.as_mut() {
            g.empty_reading_mm = HEAP_EMPTY_MM;
        }
        Bench {
            config,
            map: template.map.clone(),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_link_folder_is_held_while_its_holder_lives() {
        let dir = tempfile::tempdir().expect("tmp");
        let lock = LinkDirLock::take(dir.path()).expect("free");
        let e = LinkDirLock::take(dir.path()).expect_err("held by this process");
        assert!(e.to_string().contains("in use"), "{e}");
        drop(lock);
        let lock = LinkDirLock::take(dir.path()).expect("free again");
        drop(lock);
        // a lock left by a process that is gone (pid beyond pid_max) is taken over
        std::fs::write(dir.path().join(".lock"), "4194305\n").expect("write");
        LinkDirLock::take(dir.path()).expect("stale lock taken over");
    }
}
