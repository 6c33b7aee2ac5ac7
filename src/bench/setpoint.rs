//! One setpoint on the bench: stream and settle, read the heap gauge at rest, create the
//! record, drive on, ramp up, hold, ramp down, drive off, with the safety checks on every
//! tick and everything that happens written to the record.

use std::collections::VecDeque;
use std::path::PathBuf;
use std::time::{Duration, Instant};

use super::acquire::Acq;
use super::config::{Bench, Setpoint};
use super::live::{LiveSink, LiveStatus};
use super::stop::{StopControl, StopLevel};
use super::{BenchError, RunSummary};
use crate::devices::gateway::{Batch, Gateway};
use crate::devices::hev50::Hev50;
use crate::devices::{DeviceError, ErrorKind, Exciter, Lifecycle};
use crate::record::run_toml::Provenance;
use crate::record::{RecordWriter, RunToml};
use crate::safety::{Ramp, Trip};

/// Control period: ramp steps, safety checks and box traffic happen once per tick.
const TICK: Duration = Duration::from_millis(10);
/// Status polls (and so watchdog feeds) while the amplitude is not changing.
const POLL_EVERY: Duration = Duration::from_millis(50);
/// Streaming before drive-on: the laser's tare settles and the gauge is read at rest.
const SETTLE: Duration = Duration::from_millis(100);
const STATUS_EVERY: Duration = Duration::from_secs(1);

#[derive(Debug, Clone, Copy, PartialEq)]
enum Phase {
    RampUp,
    Hold { since: Instant, until: Instant },
    RampDown,
}

/// What one setpoint needs besides the devices.
pub(super) struct SetpointJob<'a> {
    pub bench: &'a Bench,
    pub sp: &'a Setpoint,
    pub id: &'a str,
    pub dir: PathBuf,
    /// The record's `run.toml`, all but what is measured here (the gauge's reading at
    /// rest, the start time).
    pub run: RunToml,
    /// The silo was emptied before this setpoint: its own empty reading is taken at rest.
    pub tare_heap: bool,
    pub stop: &'a StopControl,
    pub fill_height_mm: f64,
}

fn trip(id: &str, trip: Trip) -> BenchError {
    BenchError::Tripped {
        run: id.into(),
        trip,
    }
}

/// Streams until the laser's tare has settled; returns the last block and the mean heap
/// height (from the map's empty reading) over the settling time.
async fn settle(
    job: &SetpointJob<'_>,
    gw: &mut Gateway,
) -> Result<(Option<Batch>, Option<f64>), BenchError> {
    let limits = &job.bench.config.limits;
    let mut last: Option<Batch> = None;
    let (mut hsum, mut hn) = (0.0, 0u32);
    let until = Instant::now() + SETTLE;
    while Instant::now() < until || last.is_none() {
        if job.stop.level() == StopLevel::Now {
            return Err(trip(job.id, Trip::Interrupted(job.stop.reason())));
        }
        let deadline = tokio::time::Instant::now() + limits.sample_timeout() * 5;
        match gw.recv(deadline).await? {
            Some(b) => {
                hsum += b.heap.iter().map(|h| h.1).sum::<f64>();
                hn += b.heap.len() as u32;
                last = Some(b);
            }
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
    Ok((last, (hn > 0).then(|| hsum / f64::from(hn))))
}

pub(super) async fn run_setpoint(
    mut job: SetpointJob<'_>,
    ex: &mut Hev50,
    gw: &mut Gateway,
    live: &mut Vec<Box<dyn LiveSink>>,
) -> Result<RunSummary, BenchError> {
    let sp = job.sp;
    let id = job.id;
    if ex.state() == Lifecycle::Disconnected {
        ex.connect().await?;
    }
    if ex.state() == Lifecycle::Connected {
        ex.arm().await?;
    }
    if gw.state() == Lifecycle::Disconnected {
        gw.connect().await?;
    }
    gw.start_streaming(true).await?;
    let (last, h_rest) = settle(&job, gw).await?;
    let heap_offset = match (job.tare_heap, h_rest) {
        (true, Some(h)) => h,
        _ => 0.0,
    };
    if let Some(g) = job.run.scaling.as_mut().and_then(|s| s.heap_gauge.as_mut()) {
        // to 0.1 µm: far below the gauge's noise, and a readable run.toml
        let tenth_um = |v: f64| (v * 1e4).round() / 1e4;
        g.empty_reading_mm = tenth_um(g.configured_empty_reading_mm - heap_offset);
        g.height_range_mm = g.height_range_mm.map(|h| tenth_um(h - heap_offset));
    }
    job.run.provenance = Some(Provenance {
        started_utc: humantime::format_rfc3339_seconds(std::time::SystemTime::now()).to_string(),
        host: super::notebook::host_name(),
        tool_version: format!("vibrotwin {}", env!("CARGO_PKG_VERSION")),
    });
    let (writer, rec) = RecordWriter::create(&job.dir, &job.run)?;
    for s in live.iter_mut() {
        s.begin(&job.run);
    }
    let mut acq = Acq::new(rec.clone(), live, (2.0 / sp.frequency_hz).max(0.02));
    acq.heap_offset_mm = heap_offset;
    acq.fill_height_mm = job.fill_height_mm;
    acq.channels = if job.bench.config.heap_gauge.is_some() {
        2
    } else {
        1
    };
    if let Some(g) = &job.bench.config.heap_gauge {
        acq.heap_interval_s = g.interval_s();
    }
    let mut result = drive(&job, ex, gw, &mut acq, last.as_ref(), h_rest).await;
    if result.is_ok() {
        if let Err(e) = ex.stop().await {
            // The drive may still be on: the failed stop is a trip like any other.
            result = Err(trip(id, Trip::Device(e.to_string())));
        }
    }
    let end = match &result {
        Ok(hold) => {
            let detail = match job.stop.level() {
                StopLevel::None => "end of setpoint".to_string(),
                _ => format!(
                    "end of setpoint ({}: the recipe ends here)",
                    job.stop.reason()
                ),
            };
            acq.event(acq.last_t, "drive_off", &detail).map(|()| *hold)
        }
        Err(BenchError::Tripped { trip, .. }) => {
            let stopped = ex.emergency_stop().await;
            let detail = match &stopped {
                Ok(()) => format!("{trip}; drive stopped by the host"),
                Err(e) => {
                    format!("{trip}; host stop failed ({e}), the box watchdog stops the drive")
                }
            };
            let t = acq.last_t;
            acq.event(t, trip.kind(), &detail)
                .and_then(|()| acq.event(t, "estop", &detail))
                .map(|()| None)
        }
        Err(e) => {
            let t = acq.last_t;
            acq.event(t, "error", &e.to_string()).map(|()| None)
        }
    };
    let (samples, gaps) = (acq.samples, acq.gaps);
    let live = acq.live;
    // Every sender must be gone before the writer can finish.
    drop(acq.rec);
    drop(rec);
    writer.finish()?;
    for s in live.iter_mut() {
        s.end(id);
    }
    let hold_amplitude = end?;
    result?;
    let _ = gw.stop_streaming().await;
    Ok(RunSummary {
        id: id.into(),
        dir: job.dir.clone(),
        samples,
        gaps,
        measured_amplitude_mm: hold_amplitude,
    })
}

/// Drive on to drive off (exclusive); returns the measured amplitude at the end of the hold.
async fn drive(
    job: &SetpointJob<'_>,
    ex: &mut Hev50,
    gw: &mut Gateway,
    acq: &mut Acq<'_>,
    last: Option<&Batch>,
    h_rest: Option<f64>,
) -> Result<Option<f64>, BenchError> {
    let (bench, sp, id) = (job.bench, job.sp, job.id);
    let limits = &bench.config.limits;
    if let (true, Some(h)) = (job.tare_heap, h_rest) {
        if h.abs() > 2.0 {
            acq.event(
                0.0,
                "silo_not_empty",
                &format!(
                    "channel 1 (heap gauge): the emptied silo reads {h:.2} mm above the device map's empty floor; heights are measured from this reading"
                ),
            )?;
        }
    }
    // From here the drive may be on: a failure is a trip, with the host's stop.
    ex.start(sp.frequency_hz)
        .await
        .map_err(|e| trip(id, Trip::Device(e.to_string())))?;
    acq.t0 = match last {
        Some(b) => b.displacement.last().map_or(0.0, |s| s.0) + b.arrived.elapsed().as_secs_f64(),
        None => 0.0,
    };
    acq.event(0.0, "drive_on", &format!("{} Hz", sp.frequency_hz))?;
    let response = bench.config.laser.amplitude_response(sp.frequency_hz);
    let mut ramp = Ramp::new(limits.ramp_rate_mm_per_s);
    let mut phase = Phase::RampUp;
    let mut last_poll = Instant::now();
    let mut last_heartbeat = Instant::now();
    let mut last_status = Instant::now();
    let mut measured = None;
    let mut hold_amplitude = None;
    let mut seen_skipped = gw.skipped_bytes();
    let mut seen_reconnects = ex.reconnects();
    let mut gateway_down = false;
    let mut recent: VecDeque<(Instant, f64)> = Default::default();
    let mut next_tick = tokio::time::Instant::now();
    loop {
        next_tick += TICK;
        loop {
            match gw.recv(next_tick).await {
                Ok(Some(b)) => {
                    if let Some(t) = acq.take(&b)? {
                        return Err(trip(id, t));
                    }
                }
                Ok(None) => break,
                Err(e) if e.kind() == ErrorKind::Disconnected => {
                    // One event per outage, however many ticks it lasts.
                    if !std::mem::replace(&mut gateway_down, true) {
                        acq.event(acq.last_t, "gateway_disconnected", &e.to_string())?;
                    }
                    match gw.reconnect().await {
                        Ok(()) => {
                            gateway_down = false;
                            acq.event(acq.last_t, "gateway_reconnected", "")?;
                        }
                        Err(e) => tracing::warn!("gateway reconnect: {e}"),
                    }
                    break;
                }
                Err(e) => return Err(trip(id, Trip::Device(e.to_string()))),
            }
        }
        if gw.skipped_bytes() > seen_skipped {
            let n = gw.skipped_bytes() - seen_skipped;
            seen_skipped = gw.skipped_bytes();
            acq.link_noise += 1;
            acq.event(
                acq.last_t,
                "link_noise",
                &format!("gateway line: {n} byte(s) discarded by the decoder"),
            )?;
        }
        if ex.reconnects() > seen_reconnects {
            seen_reconnects = ex.reconnects();
            acq.event(
                acq.last_t,
                "exciter_link_recovered",
                "Modbus exchange failed and succeeded after reopening the port",
            )?;
        }
        if job.stop.level() == StopLevel::Now {
            return Err(trip(id, Trip::Interrupted(job.stop.reason())));
        }
        let silent = acq.last_sample.elapsed();
        if silent > limits.sample_timeout() {
            let for_ms = silent.as_millis() as u64;
            return Err(trip(id, Trip::NoSamples { for_ms }));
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
                let t = Trip::OverAmplitude {
                    measured_mm: a,
                    ceiling_mm: ceiling,
                };
                return Err(trip(id, t));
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
            ex.set_amplitude(a)
                .await
                .map_err(|e| trip(id, Trip::Device(e.to_string())))?;
        } else if last_poll.elapsed() >= POLL_EVERY {
            ex.poll()
                .await
                .map_err(|e| trip(id, Trip::Device(e.to_string())))?;
            last_poll = Instant::now();
        }
        if last_heartbeat.elapsed() >= Duration::from_millis(500) {
            let _ = gw.heartbeat(0).await;
            last_heartbeat = Instant::now();
        }
        if last_status.elapsed() >= STATUS_EVERY {
            last_status = Instant::now();
            let status = LiveStatus {
                id: id.into(),
                t_s: acq.meter.last_t(),
                phase: match phase {
                    Phase::RampUp => "ramp up".into(),
                    Phase::Hold { since, .. } => format!(
                        "hold {:.0}/{:.0} s",
                        since.elapsed().as_secs_f64(),
                        sp.duration_s
                    ),
                    Phase::RampDown => "ramp down".into(),
                },
                set_amplitude_mm: ramp.current_mm(),
                amplitude_mm: acq
                    .meter
                    .amplitude_mm(sp.frequency_hz)
                    .map(|m| m / response),
                set_frequency_hz: sp.frequency_hz,
                frequency_hz: acq.meter.frequency_hz(),
                heap_mm: acq.meter.heap_mm(),
                heap_rate_mm_per_s: acq.meter.heap_rate_mm_per_s(),
                sample_rate_hz: acq.meter.sample_rate_hz(),
                faults: acq.faults(),
            };
            for s in acq.live.iter_mut() {
                s.status(&status);
            }
        }
        phase = match phase {
            Phase::RampUp if ramp.reached(sp.amplitude_mm) => {
                acq.event(
                    acq.last_t,
                    "ramp_up_done",
                    &format!("{} mm", sp.amplitude_mm),
                )?;
                let now = Instant::now();
                Phase::Hold {
                    since: now,
                    until: now + Duration::from_secs_f64(sp.duration_s),
                }
            }
            Phase::Hold { until, .. } if Instant::now() >= until => {
                hold_amplitude = measured;
                acq.event(
                    acq.last_t,
                    "ramp_down",
                    &format!("measured amplitude {:.4} mm", measured.unwrap_or(f64::NAN)),
                )?;
                Phase::RampDown
            }
            Phase::RampDown if ramp.reached(0.0) => return Ok(hold_amplitude),
            p => p,
        };
    }
}
