//! A recipe on the bench: the checks that can be made before driving (the plan, the
//! devices' identities), then one record per setpoint, with the operator's pause to
//! empty the silo between setpoints, a graceful or immediate stop, and resuming a
//! stopped recipe into the same campaign folder.

use std::future::Future;
use std::path::{Path, PathBuf};
use std::pin::Pin;

use firmware_protocol::StatusFlags;

use super::config::{Bench, Recipe};
use super::live::LiveSink;
use super::notebook::{self, Identities};
use super::setpoint::{run_setpoint, SetpointJob};
use super::stop::{StopControl, StopLevel};
use crate::devices::fake::gateway::GatewayHandle;
use crate::devices::gateway::Gateway;
use crate::devices::hev50::Hev50;
use crate::devices::{DeviceError, Exciter};
use crate::record::check::{check_run, describe_ending};
use crate::record::run_toml::fill_height_mm;
use crate::safety::{peak_acceleration_m_s2, Trip};

#[derive(Debug, thiserror::Error)]
pub enum BenchError {
    #[error(transparent)]
    Device(#[from] DeviceError),
    #[error(transparent)]
    Record(#[from] crate::record::WriteError),
    #[error("run {run}: drive stopped: {trip}")]
    Tripped { run: String, trip: Trip },
    /// A check before driving failed; nothing was driven.
    #[error("refused before driving: {0}")]
    Preflight(String),
}

/// How a finished setpoint went.
#[derive(Debug, Clone)]
pub struct RunSummary {
    pub id: String,
    pub dir: PathBuf,
    pub samples: u64,
    pub gaps: u64,
    pub measured_amplitude_mm: Option<f64>,
}

/// How a recipe went.
#[derive(Debug, Clone, Default)]
pub struct RecipeOutcome {
    pub runs: Vec<RunSummary>,
    /// Setpoints left out because their folder exists (with `resume`).
    pub skipped: Vec<String>,
    /// Why the recipe ended before its last setpoint (a graceful stop, the operator).
    pub ended_early: Option<String>,
}

pub type BoxFuture<T> = Pin<Box<dyn Future<Output = T> + Send>>;

/// The person at the bench, for what only a person can do.
pub trait Operator: Send {
    /// Asks for the silo to be emptied and the fill poured again before `next_run`;
    /// resolves to true once confirmed, false to end the recipe here.
    fn empty_silo(&mut self, next_run: &str) -> BoxFuture<bool>;
}

/// Asks on the terminal and waits for Enter (`q` or end of input ends the recipe).
#[derive(Debug, Default)]
pub struct TerminalOperator;

impl Operator for TerminalOperator {
    fn empty_silo(&mut self, next_run: &str) -> BoxFuture<bool> {
        eprintln!(
            "\nbefore {next_run}: drive off. Empty the silo, pour the fill onto the trough again, \
             then press Enter (q and Enter ends the recipe here)"
        );
        Box::pin(async {
            tokio::task::spawn_blocking(|| {
                let mut line = String::new();
                match std::io::stdin().read_line(&mut line) {
                    Ok(0) | Err(_) => false,
                    Ok(_) => !line.trim().eq_ignore_ascii_case("q"),
                }
            })
            .await
            .unwrap_or(false)
        })
    }
}

/// The simulated operator: empties the fake silo at once.
pub struct FakeOperator {
    pub gateway: GatewayHandle,
    /// How many times it was asked.
    pub asked: std::sync::Arc<std::sync::atomic::AtomicU32>,
}

impl FakeOperator {
    pub fn new(gateway: GatewayHandle) -> Self {
        Self {
            gateway,
            asked: Default::default(),
        }
    }
}

impl Operator for FakeOperator {
    fn empty_silo(&mut self, next_run: &str) -> BoxFuture<bool> {
        tracing::info!("before {next_run}: the simulated operator empties the silo");
        self.asked.fetch_add(1, std::sync::atomic::Ordering::SeqCst);
        self.gateway.empty_silo();
        Box::pin(async { true })
    }
}

/// What a recipe run is given besides the bench and the recipe.
pub struct RunOptions {
    pub stop: StopControl,
    pub operator: Box<dyn Operator>,
    /// Receivers of the samples, events and status as they are recorded.
    pub live: Vec<Box<dyn LiveSink>>,
    /// Leave out setpoints whose folder exists and go on with the rest.
    pub resume: bool,
    /// The recipe's path, for the records.
    pub recipe_path: String,
}

impl RunOptions {
    pub fn new(operator: Box<dyn Operator>) -> Self {
        Self {
            stop: StopControl::new(),
            operator,
            live: Vec::new(),
            resume: false,
            recipe_path: String::new(),
        }
    }
}

/// One setpoint in the plan.
#[derive(Debug, Clone)]
pub struct Planned {
    pub id: String,
    pub dir: PathBuf,
    pub amplitude_mm: f64,
    pub frequency_hz: f64,
    pub ramp_s: f64,
    pub hold_s: f64,
    /// The operator empties the silo before it.
    pub pause_before: bool,
    /// Why it is left out (its folder exists and `resume` is on).
    pub skip: Option<String>,
}

/// What a recipe will do, from the checks that need no device.
#[derive(Debug, Clone)]
pub struct Plan {
    pub setpoints: Vec<Planned>,
    pub identities: Option<Identities>,
}

impl Plan {
    /// Drive time of the setpoints to be run (settling, ramps, holds), in s.
    pub fn drive_time_s(&self) -> f64 {
        self.setpoints
            .iter()
            .filter(|p| p.skip.is_none())
            .map(|p| 0.1 + 2.0 * p.ramp_s + p.hold_s)
            .sum()
    }

    pub fn pauses(&self) -> usize {
        self.setpoints
            .iter()
            .filter(|p| p.skip.is_none() && p.pause_before)
            .count()
    }

    pub fn describe(&self) -> String {
        use std::fmt::Write;
        let mut s = String::new();
        for (i, p) in self.setpoints.iter().enumerate() {
            let g = peak_acceleration_m_s2(p.amplitude_mm, p.frequency_hz) / 9.80665;
            let _ = write!(s, "  {}. {}: ", i + 1, p.id);
            if let Some(why) = &p.skip {
                let _ = writeln!(s, "skipped: {why}");
                continue;
            }
            if p.pause_before {
                let _ = write!(s, "pause (empty the silo, pour the fill); ");
            }
            let _ = writeln!(
                s,
                "{:.3} mm at {} Hz ({g:.2} g), ramp {:.2} s, hold {} s, ramp {:.2} s -> {}",
                p.amplitude_mm,
                p.frequency_hz,
                p.ramp_s,
                p.hold_s,
                p.ramp_s,
                p.dir.display()
            );
        }
        let t = self.drive_time_s();
        let _ = write!(
            s,
            "drive time {t:.1} s ({}:{:02} min)",
            (t / 60.0).floor(),
            (t % 60.0).round() as u32
        );
        match self.pauses() {
            0 => s.push('\n'),
            n => {
                let _ = writeln!(s, " plus {n} pause(s) for the operator");
            }
        }
        if let Some(ids) = &self.identities {
            s.push_str(&describe_identities(ids));
        }
        s
    }
}

fn describe_identities(ids: &Identities) -> String {
    let d = ids.record();
    let mut s = String::new();
    if let Some(e) = d.exciter {
        s.push_str(&format!(
            "exciter box on {}: firmware {}, id {}\n",
            e.port,
            e.firmware.as_deref().unwrap_or("(not in the map)"),
            e.device_id
                .map_or("(not in the map)".into(), |i| i.to_string())
        ));
    }
    if let Some(g) = d.gateway {
        s.push_str(&format!(
            "gateway on {}: firmware {}, id {:#06x}, protocol {}, {} channels, {}-bit ADC, up to {} Hz\n",
            g.port, g.firmware, g.device_id, g.protocol_version, g.channel_count, g.adc_bits, g.max_sample_rate_hz
        ));
    }
    s
}

/// The checks that need no device: limits against every setpoint, run ids that do not
/// collide, output folders that do not exist (or, with `resume`, are skipped).
pub fn plan(bench: &Bench, recipe: &Recipe, out: &Path, resume: bool) -> Result<Plan, BenchError> {
    let limits = &bench.config.limits;
    let mut seen = std::collections::HashSet::new();
    let mut setpoints = Vec::new();
    let mut fresh_start = true;
    for (i, sp) in recipe.setpoints.iter().enumerate() {
        let id = sp.run_id(&recipe.id_prefix);
        limits
            .check(sp.amplitude_mm, sp.frequency_hz)
            .map_err(|e| BenchError::Preflight(format!("setpoint[{i}] ({id}): {e}")))?;
        if !(sp.duration_s.is_finite() && sp.duration_s >= 0.0) {
            return Err(BenchError::Preflight(format!(
                "setpoint[{i}] ({id}): duration_s {} is not a duration",
                sp.duration_s
            )));
        }
        if !seen.insert(id.clone()) {
            return Err(BenchError::Preflight(format!(
                "setpoint[{i}] has the run id `{id}` of an earlier setpoint: two records cannot share a folder"
            )));
        }
        let dir = out.join(&id);
        let skip = if dir.exists() {
            if !resume {
                return Err(BenchError::Preflight(format!(
                    "{} exists: a record is never overwritten (--resume goes on with the setpoints not yet recorded; or choose another --out)",
                    dir.display()
                )));
            }
            Some(match crate::record::read_run(&dir) {
                Ok(r) => format!(
                    "recorded already: {}",
                    describe_ending(&check_run(&r).ending)
                ),
                Err(e) => {
                    format!("its folder exists (unreadable: {e}); move it away to record it again")
                }
            })
        } else {
            None
        };
        let pause_before =
            skip.is_none() && recipe.procedure.empty_silo_between_setpoints && !fresh_start;
        // What follows a setpoint, recorded now or before, finds the silo as it left it.
        fresh_start = false;
        setpoints.push(Planned {
            id,
            dir,
            amplitude_mm: sp.amplitude_mm,
            frequency_hz: sp.frequency_hz,
            ramp_s: sp.amplitude_mm / limits.ramp_rate_mm_per_s,
            hold_s: sp.duration_s,
            pause_before,
            skip,
        });
    }
    Ok(Plan {
        setpoints,
        identities: None,
    })
}

/// Connects to both devices and reads who they are; refuses a box that reports a fault
/// or already drives, a gateway without the channels or the rate the bench needs, or a
/// laser in alarm. Drives nothing.
pub async fn identify(
    bench: &Bench,
    ex: &mut Hev50,
    gw: &mut Gateway,
) -> Result<Identities, BenchError> {
    ex.connect().await?;
    let exciter = ex.identify().await?;
    let status = ex.poll().await?;
    if status.fault_code != 0 {
        return Err(BenchError::Preflight(format!(
            "the exciter's box reports fault code {}",
            status.fault_code
        )));
    }
    if status.driving {
        return Err(BenchError::Preflight(
            "the exciter's box is driving already (another host?)".into(),
        ));
    }
    gw.connect().await?;
    let info = gw
        .info()
        .copied()
        .ok_or_else(|| BenchError::Preflight("the gateway gave no identity".into()))?;
    let needed = if bench.config.heap_gauge.is_some() {
        2
    } else {
        1
    };
    if info.channel_count < needed {
        return Err(BenchError::Preflight(format!(
            "the gateway has {} channel(s); the bench config needs {needed} (laser{})",
            info.channel_count,
            if needed == 2 { " and heap gauge" } else { "" }
        )));
    }
    if info.max_sample_rate_hz < bench.config.gateway.sample_rate_hz {
        return Err(BenchError::Preflight(format!(
            "the gateway samples at most {} Hz; gateway.sample_rate_hz is {}",
            info.max_sample_rate_hz, bench.config.gateway.sample_rate_hz
        )));
    }
    let st = gw.status().await?;
    if st.status.intersects(StatusFlags::sensor_alarm(0)) {
        return Err(BenchError::Preflight(
            "the laser (channel 0) is in alarm at rest: check its alignment".into(),
        ));
    }
    if st.status.intersects(StatusFlags::sensor_alarm(1)) {
        tracing::warn!("the heap gauge (channel 1) is in alarm at rest");
    }
    Ok(Identities {
        exciter_port: ex.port().to_string(),
        exciter: Some(exciter),
        gateway_port: bench.config.gateway.port.clone(),
        gateway: Some(info),
    })
}

/// Everything `bench run` checks before driving, and nothing more.
pub async fn dry_run(
    bench: &Bench,
    recipe: &Recipe,
    out: &Path,
    resume: bool,
) -> Result<Plan, BenchError> {
    let mut plan = plan(bench, recipe, out, resume)?;
    let (mut ex, mut gw) = devices(bench);
    let ids = identify(bench, &mut ex, &mut gw).await;
    gw.disconnect().await;
    plan.identities = Some(ids?);
    Ok(plan)
}

fn devices(bench: &Bench) -> (Hev50, Gateway) {
    (
        Hev50::new(
            bench.config.exciter.port.clone(),
            bench.map.clone(),
            bench.config.limits.clone(),
        ),
        Gateway::new(bench.gateway_settings()),
    )
}

/// Runs the recipe's setpoints in turn; stops at the first trip, or after the setpoint
/// under way on a graceful stop.
pub async fn run_recipe(
    bench: &Bench,
    recipe: &Recipe,
    out: &Path,
    mut opts: RunOptions,
) -> Result<RecipeOutcome, BenchError> {
    // The plan first: nothing is opened for a recipe refused before driving.
    let plan = plan(bench, recipe, out, opts.resume)?;
    let (mut ex, mut gw) = devices(bench);
    let result = run_plan(bench, recipe, &plan, &mut opts, &mut ex, &mut gw).await;
    gw.disconnect().await;
    result
}

async fn run_plan(
    bench: &Bench,
    recipe: &Recipe,
    plan: &Plan,
    opts: &mut RunOptions,
    ex: &mut Hev50,
    gw: &mut Gateway,
) -> Result<RecipeOutcome, BenchError> {
    let ids = identify(bench, ex, gw).await?;
    let fill_h = fill_height_mm(&recipe.fill, &recipe.silo);
    let mut outcome = RecipeOutcome::default();
    let mut ran_before = false;
    for (i, (sp, planned)) in recipe.setpoints.iter().zip(&plan.setpoints).enumerate() {
        if let Some(why) = &planned.skip {
            tracing::info!("{}: {why}", planned.id);
            outcome.skipped.push(planned.id.clone());
            ran_before = true;
            continue;
        }
        if opts.stop.level() >= StopLevel::Finish {
            outcome.ended_early = Some(format!("{} before {}", opts.stop.reason(), planned.id));
            break;
        }
        if planned.pause_before {
            let stop = opts.stop.clone();
            let confirmed = tokio::select! {
                ok = opts.operator.empty_silo(&planned.id) => ok,
                _ = stop.reached(StopLevel::Finish) => false,
            };
            if !confirmed {
                let why = match opts.stop.level() {
                    StopLevel::None => "the operator ended the recipe".to_string(),
                    _ => opts.stop.reason(),
                };
                outcome.ended_early = Some(format!("{why} before {}", planned.id));
                break;
            }
        }
        // The silo is empty before the first setpoint (the operator prepared the bench)
        // and after each pause; otherwise it holds the earlier setpoints' heap.
        let emptied = planned.pause_before || !ran_before;
        let id = planned.id.clone();
        tracing::info!(
            "run {id}: {} mm at {} Hz for {} s",
            sp.amplitude_mm,
            sp.frequency_hz,
            sp.duration_s
        );
        let job = SetpointJob {
            bench,
            sp,
            id: &id,
            dir: planned.dir.clone(),
            run: notebook::run_toml(bench, recipe, &opts.recipe_path, i, sp, emptied, &ids),
            tare_heap: emptied,
            stop: &opts.stop,
            fill_height_mm: fill_h,
        };
        match run_setpoint(job, ex, gw, &mut opts.live).await {
            Ok(s) => outcome.runs.push(s),
            Err(e) => {
                // The drive goes off before the error goes up, where it may be on.
                if ex.drive_may_be_on() {
                    if let Err(stop_err) = ex.emergency_stop().await {
                        tracing::error!("emergency stop failed ({stop_err}); the box's watchdog will stop the drive");
                    }
                }
                let _ = gw.stop_streaming().await;
                return Err(e);
            }
        }
        ran_before = true;
        if opts.stop.level() >= StopLevel::Finish && i + 1 < recipe.setpoints.len() {
            outcome.ended_early = Some(format!("{} after {id}", opts.stop.reason()));
            break;
        }
    }
    Ok(outcome)
}
