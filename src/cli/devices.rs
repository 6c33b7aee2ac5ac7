//! `vibrotwin devices`: `identify` (each device's identity, firmware and status),
//! `read-gauge` (the heap gauge's raw and scaled reading, to set its empty reading), and
//! `simulate` (the HEV-50 box and the sensor gateway played on pseudo-terminals or given
//! ports, for the host side to talk to).

use std::path::PathBuf;
use std::time::Duration;

use anyhow::Context;

use super::bench::bench_config;
use crate::bench::simulated::{self, SimBench, SimOptions, HEAP_GAIN_MM_PER_S};
use crate::bench::Bench;
use crate::devices::fake::truth::{Harmonic, Playback, SimpleHeap};
use crate::devices::fake::{FakeDevice, ScheduledFault};
use crate::devices::gateway::Gateway;
use crate::devices::hev50::Hev50;
use crate::devices::Exciter;

#[derive(Debug, clap::Args)]
pub struct DevicesArgs {
    #[command(subcommand)]
    pub command: DevicesCommand,
}

#[derive(Debug, clap::Subcommand)]
pub enum DevicesCommand {
    /// Read each device's identity, firmware and status (drives nothing).
    Identify(Ports),
    /// Print the heap gauge's raw and scaled reading, averaged (to set its empty reading).
    ReadGauge {
        #[command(flatten)]
        ports: Ports,
        /// How long to average over.
        #[arg(long, default_value_t = 1.0)]
        seconds: f64,
    },
    /// Run the simulated box and gateway until Ctrl-C (or SIGTERM).
    Simulate(SimulateArgs),
}

/// Which bench, and which ports instead of its config's.
#[derive(Debug, clap::Args)]
pub struct Ports {
    /// Bench config (found as for `bench run` when not given).
    #[arg(long)]
    pub bench: Option<PathBuf>,
    #[arg(long)]
    pub exciter_port: Option<String>,
    #[arg(long)]
    pub gateway_port: Option<String>,
    /// Talk to simulated devices started in this process.
    #[arg(long)]
    pub simulate: bool,
}

#[derive(Debug, clap::Args)]
pub struct SimulateArgs {
    /// Bench config (for the register map and the sensors).
    #[arg(long)]
    pub bench: Option<PathBuf>,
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
    /// The heap height the fill can make (V_tot / (π d0² / 4)); without it the fill
    /// never runs out.
    #[arg(long)]
    pub fill_height_mm: Option<f64>,
    /// Play the motion and heap of a stored run record instead of the models.
    #[arg(long)]
    pub playback: Option<PathBuf>,
    /// Inject a fault: DEVICE:FAULT@SECONDS, e.g. `gateway:garbage:40@3`, `exciter:stall:300@5`
    /// (faults: disconnect:MS, garbage:BYTES, crc, stall:MS, reboot; gateway only:
    /// alarm:MS (laser), gauge-alarm:MS).
    #[arg(long = "fault")]
    pub faults: Vec<String>,
}

impl DevicesArgs {
    pub fn run(self) -> anyhow::Result<()> {
        match self.command {
            DevicesCommand::Simulate(a) => a.run(),
            DevicesCommand::Identify(p) => p.with_devices(|bench| Box::pin(identify(bench))),
            DevicesCommand::ReadGauge { ports, seconds } => {
                anyhow::ensure!(
                    seconds.is_finite() && (0.05..=600.0).contains(&seconds),
                    "--seconds {seconds}: give 0.05 to 600 s"
                );
                ports.with_devices(move |bench| Box::pin(read_gauge(bench, seconds)))
            }
        }
    }
}

type Job<'a> = std::pin::Pin<Box<dyn std::future::Future<Output = anyhow::Result<()>> + 'a>>;

impl Ports {
    /// Loads the bench, starts the simulated devices if asked, and runs `job` on it.
    fn with_devices(self, job: impl for<'a> FnOnce(&'a Bench) -> Job<'a>) -> anyhow::Result<()> {
        let path = bench_config(self.bench.as_deref())?;
        let mut bench = Bench::load(&path).with_context(|| "loading the bench config")?;
        if let Some(p) = self.exciter_port {
            bench.config.exciter.port = p;
        }
        if let Some(p) = self.gateway_port {
            bench.config.gateway.port = p;
        }
        let rt = tokio::runtime::Builder::new_multi_thread()
            .enable_all()
            .build()?;
        rt.block_on(async move {
            let mut _sim: Option<SimBench> = None;
            let dir = std::env::temp_dir().join(format!("vibrotwin-id-{}", std::process::id()));
            if self.simulate {
                let sim = simulated::spawn(&bench, &dir, None, None, SimOptions::default())
                    .with_context(|| "starting the simulated devices")?;
                bench = sim.bench(&bench);
                _sim = Some(sim);
            }
            let r = job(&bench).await;
            drop(_sim);
            if self.simulate {
                let _ = std::fs::remove_dir_all(&dir);
            }
            r
        })
    }
}

async fn identify(bench: &Bench) -> anyhow::Result<()> {
    let mut failed = Vec::new();
    let port = &bench.config.exciter.port;
    let mut ex = Hev50::new(port.clone(), bench.map.clone(), bench.config.limits.clone());
    let box_result = async {
        ex.connect().await?;
        let id = ex.identify().await?;
        let st = ex.poll().await?;
        anyhow::Ok((id, st))
    }
    .await;
    match box_result {
        Ok((id, st)) => println!(
            "exciter box on {port}: firmware {}, device id {}; status: {}, fault code {}, watchdog {}, drive current {:.3} A",
            id.firmware.as_deref().unwrap_or("(no register in the map)"),
            id.device_id.map_or("(no register in the map)".into(), |d| d.to_string()),
            if st.driving { "DRIVING" } else { "idle" },
            st.fault_code,
            if st.watchdog_tripped { "TRIPPED" } else { "not tripped" },
            st.drive_current_a
        ),
        Err(e) => {
            println!("exciter box on {port}: {e}");
            failed.push("exciter");
        }
    }
    let port = &bench.config.gateway.port;
    let mut gw = Gateway::new(bench.gateway_settings());
    let gw_result = async {
        gw.connect().await?;
        let st = gw.status().await?;
        anyhow::Ok(st)
    }
    .await;
    match (gw_result, gw.info()) {
        (Ok(st), Some(i)) => println!(
            "gateway on {port}: firmware {}.{}.{}, device id {:#06x}, protocol {}, {} channel(s), {}-bit ADC ({:.3} V full scale), up to {} Hz; status: {}, flags {:?}, device clock {:.3} s",
            i.firmware_version[0],
            i.firmware_version[1],
            i.firmware_version[2],
            i.device_id,
            i.protocol_version,
            i.channel_count,
            i.adc_bits,
            i.full_scale_volts(),
            i.max_sample_rate_hz,
            if st.streaming { "streaming" } else { "not streaming" },
            st.status,
            st.device_time_us as f64 * 1e-6
        ),
        (Ok(_), None) => {
            println!("gateway on {port}: answered without an identity");
            failed.push("gateway");
        }
        (Err(e), _) => {
            println!("gateway on {port}: {e}");
            failed.push("gateway");
        }
    }
    anyhow::ensure!(failed.is_empty(), "no answer from: {}", failed.join(", "));
    Ok(())
}

async fn read_gauge(bench: &Bench, seconds: f64) -> anyhow::Result<()> {
    let g = bench
        .config
        .heap_gauge
        .clone()
        .context("the bench config has no [heap_gauge]")?;
    let mut gw = Gateway::new(bench.gateway_settings());
    gw.connect().await?;
    gw.start_streaming(false).await?;
    let cal = gw.calibrations()[1];
    let until = tokio::time::Instant::now() + Duration::from_secs_f64(seconds);
    let mut counts: Vec<f64> = Vec::new();
    let mut flags = firmware_protocol::StatusFlags::EMPTY;
    while tokio::time::Instant::now() < until {
        if let Some(b) = gw.recv(until).await? {
            counts.extend(b.heap_counts.iter().map(|&c| f64::from(c)));
            flags |= b.flags;
        }
    }
    let _ = gw.stop_streaming().await;
    anyhow::ensure!(!counts.is_empty(), "the gateway sent no heap gauge samples");
    let n = counts.len() as f64;
    let mean = counts.iter().sum::<f64>() / n;
    let sd = (counts.iter().map(|c| (c - mean) * (c - mean)).sum::<f64>() / n).sqrt();
    // counts to mm is linear, so the mean reading is the reading of the mean count
    let reading = f64::from(cal.counts_to_mm(0)) + mean * f64::from(cal.mm_per_count());
    let (lo, hi) = cal.range_mm();
    println!(
        "heap gauge ({}) on channel 1: raw {mean:.1} counts (sd {sd:.1}, {} samples over {seconds} s), reading {reading:.3} mm from its centre (range {lo:.1} to {hi:.1} mm)",
        if g.model.is_empty() { "unnamed" } else { &g.model },
        counts.len()
    );
    println!(
        "heap height with heap_gauge.empty_reading_mm = {}: {:.3} mm",
        g.empty_reading_mm,
        g.height_mm(reading)
    );
    println!("over the empty silo floor, set heap_gauge.empty_reading_mm = {reading:.3}");
    if flags.intersects(firmware_protocol::StatusFlags::out_of_range(1)) {
        println!("warning: the gauge flagged out of range: the reading is clipped");
    }
    if flags.intersects(firmware_protocol::StatusFlags::sensor_alarm(1)) {
        println!("warning: the gauge raised its alarm: the reading is not to be trusted");
    }
    Ok(())
}

impl SimulateArgs {
    pub fn run(self) -> anyhow::Result<()> {
        let path = bench_config(self.bench.as_deref())?;
        let bench = Bench::load(&path).with_context(|| "loading the bench config")?;
        let faults: Vec<ScheduledFault> = self
            .faults
            .iter()
            .map(|f| ScheduledFault::parse(f))
            .collect::<Result<_, _>>()
            .map_err(anyhow::Error::msg)?;
        if let Some(h) = self.fill_height_mm {
            anyhow::ensure!(
                h.is_finite() && h > 0.0,
                "--fill-height-mm {h}: must be a positive number"
            );
        }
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
            None => {
                let heap = SimpleHeap::new(HEAP_GAIN_MM_PER_S, 10.0, 0.2);
                SimOptions {
                    motion: Box::new(Harmonic::new(self.distortion, self.cross_axis)),
                    heap: Box::new(match self.fill_height_mm {
                        Some(h) => heap.with_capacity(h),
                        None => heap,
                    }),
                    seed: 1,
                }
            }
        };
        let rt = tokio::runtime::Builder::new_multi_thread()
            .enable_all()
            .build()?;
        rt.block_on(async move {
            let sim = simulated::spawn(
                &bench,
                &self.link_dir,
                self.exciter_port,
                self.gateway_port,
                opts,
            )
            .with_context(|| "starting the simulated devices")?;
            println!("exciter (Modbus RTU) : {}", sim.exciter_path.display());
            println!("gateway (sensors)    : {}", sim.gateway_path.display());
            println!("press Ctrl-C to stop");
            for f in faults {
                let (ex, gw) = (sim.exciter.clone(), sim.gateway.clone());
                tokio::spawn(async move {
                    tokio::time::sleep(Duration::from_secs_f64(f.at_s)).await;
                    tracing::info!("injecting {:?} into the {:?}", f.fault, f.device);
                    match f.device {
                        FakeDevice::Gateway => gw.inject(f.fault),
                        FakeDevice::Exciter => ex.inject(f.fault),
                    }
                });
            }
            use tokio::signal::unix::{signal, SignalKind};
            let mut term = signal(SignalKind::terminate())?;
            let mut hup = signal(SignalKind::hangup())?;
            tokio::select! {
                r = tokio::signal::ctrl_c() => r?,
                _ = term.recv() => {}
                _ = hup.recv() => {}
            }
            drop(sim); // removes the links' lock
            anyhow::Ok(())
        })
    }
}
