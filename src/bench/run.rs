//! One bench run per setpoint: connect, check, ramp up, record, ramp down, with the
//! safety checks on every tick and everything that happens written to the record.

use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;
use std::time::{Duration, Instant};

use firmware_protocol::StatusFlags;

use super::config::{Bench, Recipe, Setpoint};
use crate::devices::gateway::{Batch, Gateway};
use crate::devices::hev50::Hev50;
use crate::devices::{DeviceError, ErrorKind, Exciter};
use crate::record::run_toml::{Drive, RunInfo, RunToml, FORMAT};
use crate::record::{RecordWriter, Recorder};
use crate::safety::{AmplitudeMonitor, Ramp, Trip};

/// Control period: ramp steps, safety checks and box traffic happen once per tick.
const TICK: Duration = Duration::from_millis(10);
/// Status polls (and so watchdog feeds) while the amplitude is not changing.
const POLL_EVERY: Duration = Duration::from_millis(50);

#[derive(Debug, thiserror::Error)]
pub enum BenchError {
    #[error(transparent)]
    Device(#[from] DeviceError),
    #[error(transparent)]
    Record(#[from] crate::record::WriteError),
    #[error("run {run}: drive stopped: {trip}")]
    Tripped { run: String, trip: Trip },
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

#[derive(Debug, Clone, Copy, PartialEq)]
enum Phase {
    RampUp,
    Hold { until: Instant },
    RampDown,
}

/// Runs every setpoint of `recipe` in turn; stops at the first trip.
pub async fn run_recipe(
    bench: &Bench,
    recipe: &Recipe,
    out: &Path,
    stop: Arc<AtomicBool>,
) -> Result<Vec<RunSummary>, BenchError> {
    let mut done = Vec::new();
    let mut ex = Hev50::new(
        bench.config.exciter.port.clone(),
        bench.map.clone(),
        bench.config.limits.clone(),
    );
    let mut gw = Gateway::new(bench.gateway_settings());
    for sp in &recipe.setpoints {
        let id = sp.run_id(&recipe.id_prefix);
        tracing::info!(
            "run {id}: {} mm at {} Hz for {} s",
            sp.amplitude_mm,
            sp.frequency_hz,
            sp.duration_s
        );
        let res = run_setpoint(bench, recipe, sp, &id, out, &mut ex, &mut gw, &stop).await;
        match res {
            Ok(s) => done.push(s),
            Err(e) => {
                // Whatever went wrong, the drive goes off before the error goes up.
                if let Err(stop_err) = ex.emergency_stop().await {
                    tracing::error!("emergency stop failed ({stop_err}); the box's watchdog will stop the drive");
                }
                let _ = gw.stop_streaming().await;
                return Err(e);
            }
        }
    }
    Ok(done)
}

fn run_toml(recipe: &Recipe, sp: &Setpoint, id: &str) -> RunToml {
    RunToml {
        format: FORMAT.into(),
        run: RunInfo {
            id: id.into(),
            notes: recipe.notes.clone(),
        },
        drive: Drive {
            amplitude_mm: sp.amplitude_mm,
            frequency_hz: sp.frequency_hz,
        },
        trough: recipe.trough.clone(),
        fill: recipe.fill.clone(),
        silo: recipe.silo.clone(),
        sensor: None,
    }
}

struct Acq {
    rec: Recorder,
    /// Device time (s) of drive-on; record time is device time minus this.
    t0: f64,
    monitor: AmplitudeMonitor,
    last_sample: Instant,
    last_t: f64,
    heap_acc: (f64, f64, u32),
    heap_interval_s: f64,
    heap_next: f64,
    samples: u64,
    gaps: u64,
}

impl Acq {
    fn take(&mut self, b: &Batch) -> Result<Option<Trip>, BenchError> {
        if let Some(lost) = &b.lost {
            self.gaps += 1;
            let detail = format!(
                "{} frame(s) lost; no samples between t = {:.6} s and {:.6} s",
                lost.frames_lost,
                lost.from_s - self.t0,
                lost.to_s - self.t0
            );
            tracing::warn!("gap: {detail}");
            self.rec.event(lost.from_s - self.t0, "gap", &detail)?;
        }
        for &(t, x) in &b.displacement {
            let t = t - self.t0;
            self.rec.displacement(t, x)?;
            self.monitor.push(t, x);
            self.last_t = t;
            self.samples += 1;
        }
        for &(t, h) in &b.heap {
            let t = t - self.t0;
            self.heap_acc = (
                self.heap_acc.0 + t,
                self.heap_acc.1 + h,
                self.heap_acc.2 + 1,
            );
            if t >= self.heap_next {
                let n = f64::from(self.heap_acc.2);
                self.rec.heap(self.heap_acc.0 / n, self.heap_acc.1 / n)?;
                self.heap_acc = (0.0, 0.0, 0);
                self.heap_next = t + self.heap_interval_s;
            }
        }
        if !b.displacement.is_empty() {
            self.last_sample = b.arrived;
        }
        if b.flags.intersects(StatusFlags::sensor_alarm(0)) {
            return Ok(Some(Trip::SensorAlarm));
        }
        if b.flags.intersects(StatusFlags::out_of_range(0)) {
            self.rec.event(
                self.last_t,
                "out_of_range",
                "displacement sensor out of its range",
            )?;
        }
        Ok(None)
    }
}

#[allow(clippy::too_many_arguments)]
async fn run_setpoint(
    bench: &Bench,
    recipe: &Recipe,
    sp: &Setpoint,
    id: &str,
    out: &Path,
    ex: &mut Hev50,
    gw: &mut Gateway,
    stop: &AtomicBool,
) -> Result<RunSummary, BenchError> {
    let limits = &bench.config.limits;
    // Connect and check both devices before anything moves.
    if ex.state() == crate::devices::Lifecycle::Disconnected {
        ex.connect().await?;
    }
    if ex.state() == crate::devices::Lifecycle::Connected {
        ex.arm().await?;
    }
    if gw.state() == crate::devices::Lifecycle::Disconnected {
        gw.connect().await?;
    }
    gw.start_streaming(true).await?;
    // Wait for the stream to flow and note where device time stands.
    let mut last: Option<Batch> = None;
    let settle = Instant::now() + Duration::from_millis(100);
    while Instant::now() < settle || last.is_none() {
        let deadline = tokio::time::Instant::now() + limits.sample_timeout() * 5;
        match gw.recv(deadline).await? {
            Some(b) => last = Some(b),
            None => {
                return Err(DeviceError::new(
                    ErrorKind::Timeout,
                    "gateway",
                    "no samples after start",
                )
                .into())
            }
        }
    }
    let dir = out.join(id);
    let (writer, rec) = RecordWriter::create(&dir, &run_toml(recipe, sp, id))?;
    ex.start(sp.frequency_hz).await?;
    let t0 = match &last {
        Some(b) => b.displacement.last().map_or(0.0, |s| s.0) + b.arrived.elapsed().as_secs_f64(),
        None => 0.0,
    };
    rec.event(0.0, "drive_on", &format!("{} Hz", sp.frequency_hz))?;
    let period = 1.0 / sp.frequency_hz;
    let mut acq = Acq {
        rec: rec.clone(),
        t0,
        monitor: AmplitudeMonitor::new((2.0 * period).max(0.02)),
        last_sample: Instant::now(),
        last_t: 0.0,
        heap_acc: (0.0, 0.0, 0),
        heap_interval_s: bench.config.gateway.heap_interval_ms as f64 * 1e-3,
        heap_next: 0.0,
        samples: 0,
        gaps: 0,
    };
    let mut ramp = Ramp::new(limits.ramp_rate_mm_per_s);
    let mut phase = Phase::RampUp;
    let mut last_poll = Instant::now();
    let mut last_heartbeat = Instant::now();
    let mut measured = None;
    let mut hold_amplitude = None;
    let mut seen_skipped = gw.skipped_bytes();
    let mut seen_reconnects = ex.reconnects();
    let mut recent: std::collections::VecDeque<(Instant, f64)> = Default::default();
    let mut next_tick = tokio::time::Instant::now();
    let result: Result<(), BenchError> = async {
        loop {
            next_tick += TICK;
            loop {
                match gw.recv(next_tick).await {
                    Ok(Some(b)) => {
                        if let Some(trip) = acq.take(&b)? {
                            return Err(BenchError::Tripped {
                                run: id.into(),
                                trip,
                            });
                        }
                    }
                    Ok(None) => break,
                    Err(e) if e.kind() == ErrorKind::Disconnected => {
                        acq.rec
                            .event(acq.last_t, "gateway_disconnected", &e.to_string())?;
                        match gw.reconnect().await {
                            Ok(()) => acq.rec.event(acq.last_t, "gateway_reconnected", "")?,
                            Err(e) => tracing::warn!("gateway reconnect: {e}"),
                        }
                        break;
                    }
                    Err(e) => {
                        return Err(BenchError::Tripped {
                            run: id.into(),
                            trip: Trip::Device(e.to_string()),
                        })
                    }
                }
            }
            if gw.skipped_bytes() > seen_skipped {
                let n = gw.skipped_bytes() - seen_skipped;
                seen_skipped = gw.skipped_bytes();
                acq.rec.event(
                    acq.last_t,
                    "link_noise",
                    &format!("gateway line: {n} byte(s) discarded by the decoder"),
                )?;
            }
            if ex.reconnects() > seen_reconnects {
                seen_reconnects = ex.reconnects();
                acq.rec.event(
                    acq.last_t,
                    "exciter_link_recovered",
                    "Modbus exchange failed and succeeded after reopening the port",
                )?;
            }
            if stop.load(Ordering::SeqCst) {
                return Err(BenchError::Tripped {
                    run: id.into(),
                    trip: Trip::Interrupted,
                });
            }
            let silent = acq.last_sample.elapsed();
            if silent > limits.sample_timeout() {
                let trip = Trip::NoSamples {
                    for_ms: silent.as_millis() as u64,
                };
                return Err(BenchError::Tripped {
                    run: id.into(),
                    trip,
                });
            }
            if let Some(a) = acq.monitor.amplitude_mm() {
                measured = Some(a);
                // The measured amplitude lags the setpoint (exciter response, sensor lag,
                // the window itself): compare with the highest setpoint of the last 100 ms.
                let reference = recent
                    .iter()
                    .map(|&(_, a)| a)
                    .fold(ramp.current_mm(), f64::max);
                let ceiling = limits.amplitude_ceiling_mm(reference);
                if a > ceiling {
                    let trip = Trip::OverAmplitude {
                        measured_mm: a,
                        ceiling_mm: ceiling,
                    };
                    return Err(BenchError::Tripped {
                        run: id.into(),
                        trip,
                    });
                }
            }
            let target = match phase {
                Phase::RampUp | Phase::Hold { .. } => sp.amplitude_mm,
                Phase::RampDown => 0.0,
            };
            let before = ramp.current_mm();
            let a = ramp.step(target, TICK);
            recent.push_back((Instant::now(), a));
            while recent
                .front()
                .is_some_and(|&(t, _)| t.elapsed() > Duration::from_millis(100))
            {
                recent.pop_front();
            }
            if (a - before).abs() > 0.0 {
                ex.set_amplitude(a).await?;
            } else if last_poll.elapsed() >= POLL_EVERY {
                ex.poll().await.map_err(|e| BenchError::Tripped {
                    run: id.into(),
                    trip: Trip::Device(e.to_string()),
                })?;
                last_poll = Instant::now();
            }
            if last_heartbeat.elapsed() >= Duration::from_millis(500) {
                let _ = gw.heartbeat(0).await;
                last_heartbeat = Instant::now();
            }
            phase = match phase {
                Phase::RampUp if ramp.reached(sp.amplitude_mm) => {
                    acq.rec.event(
                        acq.last_t,
                        "ramp_up_done",
                        &format!("{} mm", sp.amplitude_mm),
                    )?;
                    Phase::Hold {
                        until: Instant::now() + Duration::from_secs_f64(sp.duration_s),
                    }
                }
                Phase::Hold { until } if Instant::now() >= until => {
                    hold_amplitude = measured;
                    acq.rec.event(
                        acq.last_t,
                        "ramp_down",
                        &format!("measured amplitude {:.4} mm", measured.unwrap_or(f64::NAN)),
                    )?;
                    Phase::RampDown
                }
                Phase::RampDown if ramp.reached(0.0) => return Ok(()),
                p => p,
            };
        }
    }
    .await;
    let end = match &result {
        Ok(()) => {
            ex.stop().await?;
            acq.rec.event(acq.last_t, "drive_off", "end of setpoint")
        }
        Err(BenchError::Tripped { trip, .. }) => {
            let stopped = ex.emergency_stop().await;
            let detail = match &stopped {
                Ok(()) => format!("{trip}; drive stopped by the host"),
                Err(e) => {
                    format!("{trip}; host stop failed ({e}), the box watchdog stops the drive")
                }
            };
            acq.rec.event(acq.last_t, trip.kind(), &detail)?;
            acq.rec.event(acq.last_t, "estop", &detail)
        }
        Err(e) => acq.rec.event(acq.last_t, "error", &e.to_string()),
    };
    let (samples, gaps) = (acq.samples, acq.gaps);
    drop(acq);
    drop(rec);
    writer.finish()?;
    end?;
    result?;
    let _ = gw.stop_streaming().await;
    Ok(RunSummary {
        id: id.into(),
        dir,
        samples,
        gaps,
        measured_amplitude_mm: hold_amplitude,
    })
}
