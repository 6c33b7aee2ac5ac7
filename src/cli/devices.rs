//! `vibrotwin devices simulate`: plays the HEV-50 box and the sensor gateway on
//! pseudo-terminals (or given ports) and prints the paths for the host side.

use std::path::PathBuf;
use std::time::Duration;

use anyhow::Context;

use crate::bench::simulated::{self, SimOptions};
use crate::bench::Bench;
use crate::devices::sim::truth::{Harmonic, Playback, SimpleHeap};
use crate::devices::sim::Fault;

#[derive(Debug, clap::Args)]
pub struct DevicesArgs {
    #[command(subcommand)]
    pub command: DevicesCommand,
}

#[derive(Debug, clap::Subcommand)]
pub enum DevicesCommand {
    /// Run the simulated box and gateway until Ctrl-C.
    Simulate(SimulateArgs),
}

#[derive(Debug, clap::Args)]
pub struct SimulateArgs {
    /// Bench config (for the register map).
    #[arg(long, default_value = "configs/devices/bench.toml")]
    pub bench: PathBuf,
    /// Folder for the stable links `hev50` and `gateway` to the pty slaves.
    #[arg(long, default_value = "/tmp/vibrotwin-sim")]
    pub link_dir: PathBuf,
    /// Use this serial device for the box instead of a pty.
    #[arg(long)]
    pub exciter_port: Option<String>,
    /// Use this serial device for the gateway instead of a pty.
    #[arg(long)]
    pub gateway_port: Option<String>,
    /// Second-harmonic distortion of the trough motion, as a fraction of A.
    #[arg(long, default_value_t = 0.02)]
    pub distortion: f64,
    /// Cross-axis motion seen by the laser, as a fraction of A.
    #[arg(long, default_value_t = 0.01)]
    pub cross_axis: f64,
    /// Play the motion and heap of a stored run record instead of the models.
    #[arg(long)]
    pub playback: Option<PathBuf>,
    /// Inject a fault: DEVICE:FAULT@SECONDS, e.g. `gateway:garbage:40@3`, `exciter:stall:300@5`
    /// (faults: disconnect:MS, garbage:BYTES, crc, stall:MS, reboot, alarm:MS).
    #[arg(long = "fault")]
    pub faults: Vec<String>,
}

impl DevicesArgs {
    pub fn run(self) -> anyhow::Result<()> {
        match self.command {
            DevicesCommand::Simulate(a) => a.run(),
        }
    }
}

fn parse_scheduled(s: &str) -> anyhow::Result<(bool, Fault, f64)> {
    let (spec, at) = s
        .rsplit_once('@')
        .with_context(|| format!("--fault `{s}`: missing @SECONDS"))?;
    let at: f64 = at
        .parse()
        .with_context(|| format!("--fault `{s}`: bad time"))?;
    let (dev, fault) = spec
        .split_once(':')
        .with_context(|| format!("--fault `{s}`: expected DEVICE:FAULT"))?;
    let on_gateway = match dev {
        "gateway" => true,
        "exciter" => false,
        other => anyhow::bail!("--fault `{s}`: unknown device `{other}` (exciter or gateway)"),
    };
    let fault = Fault::parse(fault).map_err(anyhow::Error::msg)?;
    Ok((on_gateway, fault, at))
}

impl SimulateArgs {
    pub fn run(self) -> anyhow::Result<()> {
        let bench = Bench::load(&self.bench).with_context(|| "loading the bench config")?;
        let faults: Vec<_> = self
            .faults
            .iter()
            .map(|f| parse_scheduled(f))
            .collect::<anyhow::Result<_>>()?;
        let opts = match &self.playback {
            Some(dir) => {
                let run =
                    crate::record::read_run(dir).with_context(|| "loading the playback record")?;
                SimOptions {
                    motion: Box::new(Playback::displacement(&run)),
                    heap: Box::new(Playback::heap(&run)),
                    seed: 1,
                }
            }
            None => SimOptions {
                motion: Box::new(Harmonic::new(self.distortion, self.cross_axis)),
                heap: Box::new(SimpleHeap::new(2.0, 10.0, 0.2)),
                seed: 1,
            },
        };
        let rt = tokio::runtime::Builder::new_multi_thread()
            .enable_all()
            .build()?;
        rt.block_on(async move {
            let sim = simulated::spawn(
                &bench.map,
                &self.link_dir,
                self.exciter_port,
                self.gateway_port,
                opts,
            )
            .with_context(|| "starting the simulated devices")?;
            println!("exciter (Modbus RTU) : {}", sim.exciter_path.display());
            println!("gateway (sensors)    : {}", sim.gateway_path.display());
            println!("press Ctrl-C to stop");
            for (on_gw, fault, at) in faults {
                let (ex, gw) = (sim.exciter.clone(), sim.gateway.clone());
                tokio::spawn(async move {
                    tokio::time::sleep(Duration::from_secs_f64(at)).await;
                    tracing::info!("injecting {fault:?}");
                    if on_gw {
                        gw.inject(fault)
                    } else {
                        ex.inject(fault)
                    }
                });
            }
            tokio::signal::ctrl_c().await?;
            anyhow::Ok(())
        })
    }
}
