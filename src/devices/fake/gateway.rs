//! The simulated sensor gateway: a microcontroller with a hardware-timed ADC sampling the
//! HG-C1030 on the trough (channel 0) and the heap gauge (channel 1), speaking the
//! `firmware-protocol` bytes. Sample times come from the device clock, not from when the
//! host happens to read, so host jitter never shows in the timestamps.

use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};

use firmware_protocol::{
    encode, Calibration, Command, Decoder, DeviceInfo, FeedResult, Frame, HeartbeatReply, Message,
    NackReason, SampleBlock, StatusFlags, HOST_TIMEOUT_MS, MAX_FRAME_LEN, PROTOCOL_VERSION,
};
use tokio::io::{AsyncReadExt, AsyncWriteExt};
use tokio::sync::mpsc;

use super::exciter_box::BoxState;
use super::faults::{Fault, Rng};
use super::port::{is_no_peer, SimPort};
use super::truth::{DriveNow, HeapTruth, MotionTruth};
use crate::devices::sensors::{HeapGauge, Laser};

pub const ADC_BITS: u8 = 12;
pub const FULL_SCALE_MV: u16 = 5000;
pub const MAX_RATE_HZ: u32 = 20_000;
/// What the fake gateway says it is in its handshake.
pub const FIRMWARE_VERSION: [u8; 3] = [0, 1, 0];
pub const DEVICE_ID: u32 = 0x5151;
/// Sensor noise (1 σ); the HG-C1030's repeatability is 10 µm.
pub const SENSOR_NOISE_MM: f64 = 0.004;
/// Heap gauge noise (1 σ).
pub const GAUGE_NOISE_MM: f64 = 0.05;

/// Heap gauge geometry: the gauge reads +`HEAP_EMPTY_MM` (far end) over an empty silo, and
/// less as the heap rises towards it.
pub const HEAP_EMPTY_MM: f64 = 30.0;

pub struct GatewaySetup {
    pub motion: Box<dyn MotionTruth>,
    pub heap: Box<dyn HeapTruth>,
    /// The exciter whose motion the laser sees.
    pub drive: Arc<Mutex<BoxState>>,
    pub seed: u64,
    /// The laser as the device map describes it: its scaling, response lag and gain
    /// are what this gateway's channel 0 does to the true motion.
    pub laser: Laser,
    /// The heap gauge's scaling (its empty reading is the fake's own, `HEAP_EMPTY_MM`).
    pub gauge: HeapGauge,
}

/// What can be done to the fake gateway from outside: a fault, or the operator's hands.
enum Control {
    Fault(Fault),
    EmptySilo,
}

#[derive(Clone)]
pub struct GatewayHandle {
    control: mpsc::UnboundedSender<Control>,
    host_path: String,
}

impl GatewayHandle {
    pub fn inject(&self, f: Fault) {
        let _ = self.control.send(Control::Fault(f));
    }

    /// The simulated operator empties the silo and pours the fill again.
    pub fn empty_silo(&self) {
        let _ = self.control.send(Control::EmptySilo);
    }

    pub fn host_path(&self) -> String {
        self.host_path.clone()
    }
}

pub fn spawn(port: SimPort, setup: GatewaySetup) -> GatewayHandle {
    let (tx, rx) = mpsc::unbounded_channel();
    let host_path = port.host_path();
    tokio::spawn(Device::new(setup).run(port, rx));
    GatewayHandle {
        control: tx,
        host_path,
    }
}

struct Device {
    setup: GatewaySetup,
    rng: Rng,
    boot: Instant,
    seq: u16,
    rate_hz: u32,
    streaming: Option<u8>,
    next_sample: u64,
    stream_start: bool,
    lag_x: f64,
    zero_counts: [Option<u16>; 2],
    alarm_until: [Option<Instant>; 2],
    stall_until: Option<Instant>,
    last_host_frame: Instant,
    garbage: usize,
    corrupt: u32,
    dropped: bool,
}

impl Device {
    fn new(setup: GatewaySetup) -> Self {
        let now = Instant::now();
        Self {
            rng: Rng::new(setup.seed),
            setup,
            boot: now,
            seq: 0,
            rate_hz: 1000,
            streaming: None,
            next_sample: 0,
            stream_start: false,
            lag_x: 0.0,
            zero_counts: [None; 2],
            alarm_until: [None; 2],
            stall_until: None,
            last_host_frame: now,
            garbage: 0,
            corrupt: 0,
            dropped: false,
        }
    }

    fn reboot(&mut self) {
        let now = Instant::now();
        self.boot = now;
        self.seq = 0;
        self.rate_hz = 1000;
        self.streaming = None;
        self.zero_counts = [None; 2];
        self.stall_until = Some(now + super::exciter_box::BOOT_TIME);
    }

    fn now_us(&self) -> u64 {
        self.boot.elapsed().as_micros() as u64
    }

    fn interval_ns(&self) -> u64 {
        1_000_000_000 / u64::from(self.rate_hz.max(1))
    }

    fn calibrations(&self) -> [Calibration; 2] {
        let fs = f32::from(FULL_SCALE_MV) / 1000.0;
        [
            self.setup.laser.calibration(ADC_BITS, fs),
            self.setup.gauge.calibration(ADC_BITS, fs),
        ]
    }

    async fn run(mut self, mut port: SimPort, mut faults: mpsc::UnboundedReceiver<Control>) {
        let mut decoder = Decoder::<MAX_FRAME_LEN>::new();
        let mut buf = [0u8; 256];
        let mut tick = tokio::time::interval(Duration::from_millis(2));
        loop {
            let Some(stream) = port.stream() else {
                tokio::time::sleep(Duration::from_millis(5)).await;
                continue;
            };
            let mut out: Vec<u8> = Vec::new();
            tokio::select! {
                r = stream.read(&mut buf) => match r {
                    Ok(n) if n > 0 => {
                        if !self.stalled() {
                            let mut input = &buf[..n];
                            loop {
                                match decoder.feed(input) {
                                    FeedResult::Consumed => break,
                                    FeedResult::Frame { frame, remaining, .. } => {
                                        input = remaining;
                                        self.last_host_frame = Instant::now();
                                        self.answer(&frame, &mut out);
                                    }
                                    FeedResult::Error { remaining, .. } => input = remaining,
                                }
                            }
                        }
                    }
                    Err(e) if !is_no_peer(&e) => tracing::warn!("simulated gateway: line error {e}"),
                    _ => tokio::time::sleep(Duration::from_millis(5)).await,
                },
                _ = tick.tick() => self.sample(&mut out),
                f = faults.recv() => match f {
                    None => return,
                    Some(Control::EmptySilo) => self.setup.heap.empty(),
                    Some(Control::Fault(Fault::Disconnect { for_ms })) => {
                        port.close();
                        tokio::time::sleep(Fault::duration(for_ms)).await;
                        if let Err(e) = port.reopen() {
                            tracing::error!("simulated gateway: cannot reopen its line: {e}");
                        }
                        continue;
                    }
                    Some(Control::Fault(f)) => self.fault(f),
                },
            }
            if !out.is_empty() {
                if let Some(s) = port.stream() {
                    let _ = s.write_all(&out).await;
                }
            }
        }
    }

    fn fault(&mut self, f: Fault) {
        let now = Instant::now();
        match f {
            // Handled in the loop: it closes and reopens the line.
            Fault::Disconnect { .. } => {}
            Fault::Garbage { bytes } => self.garbage = bytes,
            Fault::CorruptCrc => self.corrupt += 1,
            Fault::Stall { for_ms } => self.stall_until = Some(now + Fault::duration(for_ms)),
            Fault::Reboot => self.reboot(),
            Fault::SensorAlarm { channel, for_ms } => {
                if let Some(a) = self.alarm_until.get_mut(usize::from(channel)) {
                    *a = Some(now + Fault::duration(for_ms));
                }
            }
        }
    }

    fn stalled(&self) -> bool {
        self.stall_until.is_some_and(|t| Instant::now() < t)
    }

    fn send(&mut self, msg: Message, out: &mut Vec<u8>) {
        let mut frame = [0u8; MAX_FRAME_LEN];
        let seq = self.seq;
        self.seq = self.seq.wrapping_add(1);
        if self.stalled() {
            self.dropped = true; // the frame's seq is used up: the host sees the gap
            return;
        }
        let Ok(n) = encode(&Frame::new(seq, msg), &mut frame) else {
            return;
        };
        if self.garbage > 0 {
            out.extend((0..self.garbage).map(|_| self.rng.next_u64() as u8));
            self.garbage = 0;
        }
        if self.corrupt > 0 {
            frame[n - 1] ^= 0x5A;
            self.corrupt -= 1;
        }
        out.extend_from_slice(&frame[..n]);
    }

    fn answer(&mut self, frame: &Frame, out: &mut Vec<u8>) {
        let id = frame.seq;
        let ack = Message::Ack { in_reply_to: id };
        let nack = |reason| Message::Nack {
            in_reply_to: id,
            reason,
        };
        let reply = match frame.message {
            Message::Hello { protocol_version } if protocol_version == PROTOCOL_VERSION => {
                Message::HelloAck(DeviceInfo {
                    protocol_version: PROTOCOL_VERSION,
                    firmware_version: FIRMWARE_VERSION,
                    device_id: DEVICE_ID,
                    channel_count: 2,
                    adc_bits: ADC_BITS,
                    full_scale_mv: FULL_SCALE_MV,
                    max_sample_rate_hz: MAX_RATE_HZ,
                })
            }
            Message::Hello { .. } => nack(NackReason::VersionMismatch),
            Message::Command(Command::SetSampleRate { hz }) => {
                if self.streaming.is_some() {
                    nack(NackReason::Busy)
                } else if hz == 0 || hz > MAX_RATE_HZ {
                    nack(NackReason::SampleRateOutOfRange)
                } else {
                    self.rate_hz = hz;
                    ack
                }
            }
            Message::Command(Command::StartStreaming { channel_mask }) => {
                if channel_mask == 0 || channel_mask & !0b11 != 0 {
                    nack(NackReason::NoSuchChannel)
                } else {
                    if self.streaming.is_none() {
                        self.next_sample = self.now_us() * 1000 / self.interval_ns() + 1;
                        self.stream_start = true;
                    }
                    self.streaming = Some(channel_mask);
                    ack
                }
            }
            Message::Command(Command::StopStreaming) => {
                self.streaming = None;
                ack
            }
            Message::Command(Command::Zero { channel }) if channel < 2 => {
                let t = self.now_us() as f64 * 1e-6;
                let (raw, _) = self.raw_counts(t);
                self.zero_counts[channel as usize] = Some(raw[channel as usize]);
                ack
            }
            Message::Command(Command::Zero { .. }) => nack(NackReason::NoSuchChannel),
            Message::Command(Command::Heartbeat { host_time_us }) => {
                Message::HeartbeatReply(HeartbeatReply {
                    in_reply_to: id,
                    host_time_us,
                    device_time_us: self.now_us(),
                    status: self.flags([false; 2]),
                    streaming: self.streaming.is_some(),
                })
            }
            _ => nack(NackReason::Unsupported),
        };
        self.send(reply, out);
    }

    fn drive(&self) -> DriveNow {
        let st = self.setup.drive.lock().unwrap_or_else(|p| p.into_inner());
        DriveNow {
            amplitude_mm: st.amplitude_mm,
            frequency_hz: st.frequency_hz,
        }
    }

    /// Both channels' ADC counts at device time `t`, before any tare, and whether each
    /// reading lies outside its sensor's range (where the output is pinned at a rail).
    /// Channel 0 reads the lagged laser state, so call this after stepping the lag.
    fn raw_counts(&mut self, t: f64) -> ([u16; 2], [bool; 2]) {
        let [c0, c1] = self.calibrations();
        let h = self.setup.heap.h_mm(t, self.drive());
        let x = self.setup.laser.gain * self.lag_x + SENSOR_NOISE_MM * self.rng.normal();
        let gauge = HEAP_EMPTY_MM - h + GAUGE_NOISE_MM * self.rng.normal();
        let outside = |c: &Calibration, v: f64| {
            let (lo, hi) = c.range_mm();
            !(f64::from(lo)..=f64::from(hi)).contains(&v)
        };
        (
            [c0.mm_to_counts(x as f32), c1.mm_to_counts(gauge as f32)],
            [outside(&c0, x), outside(&c1, gauge)],
        )
    }

    fn flags(&self, out_of_range: [bool; 2]) -> StatusFlags {
        let mut f = StatusFlags::EMPTY;
        let now = Instant::now();
        for ch in 0..2u8 {
            if self.alarm_until[usize::from(ch)].is_some_and(|t| now < t) {
                f = f.union(StatusFlags::sensor_alarm(ch));
            }
            if out_of_range[usize::from(ch)] {
                f = f.union(StatusFlags::out_of_range(ch));
            }
        }
        f
    }

    /// Emits every block whose samples are due by now, as the ADC's DMA would.
    fn sample(&mut self, out: &mut Vec<u8>) {
        let Some(mask) = self.streaming else { return };
        if self.last_host_frame.elapsed() > Duration::from_millis(u64::from(HOST_TIMEOUT_MS)) {
            self.streaming = None; // the host went quiet: stop, as the firmware does
            return;
        }
        let interval = self.interval_ns();
        // ~2 ms of samples per block, within the protocol's limit.
        let per_block =
            ((2_000_000 / interval) as usize).clamp(1, firmware_protocol::MAX_SAMPLES_PER_BLOCK);
        let channels: Vec<usize> = (0..2).filter(|c| mask & (1 << c) != 0).collect();
        let now_ns = self.now_us() * 1000;
        let cals = self.calibrations();
        let tau = self.setup.laser.response_time_constant_s;
        while (self.next_sample + per_block as u64) * interval <= now_ns {
            let first = self.next_sample;
            let mut counts = Vec::with_capacity(per_block * channels.len());
            let mut oor = [false; 2];
            for k in 0..per_block as u64 {
                let t = ((first + k) * interval) as f64 * 1e-9;
                let x = self.setup.motion.x_mm(t, self.drive());
                // First-order sensor lag, stepped at the sample interval.
                let a = if tau > 0.0 {
                    1.0 - (-(interval as f64 * 1e-9) / tau).exp()
                } else {
                    1.0
                };
                self.lag_x += (x - self.lag_x) * a;
                let (raw, outside) = self.raw_counts(t);
                for &c in &channels {
                    let mut v = raw[c];
                    if let Some(z) = self.zero_counts[c] {
                        // Tare: the zero reading becomes the measuring centre's count.
                        let cal = cals[c];
                        let centre = i32::from(cal.mm_to_counts(0.0));
                        v = (i32::from(v) - i32::from(z) + centre)
                            .clamp(0, i32::from(cal.max_count)) as u16;
                    }
                    counts.push(v);
                    oor[c] |= outside[c];
                }
            }
            self.next_sample += per_block as u64;
            let mut flags = self.flags(oor);
            if std::mem::take(&mut self.stream_start) {
                flags = flags.union(StatusFlags::STREAM_START);
            }
            if std::mem::take(&mut self.dropped) {
                flags = flags.union(StatusFlags::TX_DROPPED);
            }
            let Ok(block) = SampleBlock::new(
                mask,
                interval as u32,
                first * interval / 1000,
                flags,
                &counts,
            ) else {
                return;
            };
            self.send(Message::SampleBlock(block), out);
        }
    }
}
