//! Host driver for the sensor gateway (`firmware-protocol` over serial): version
//! handshake, streaming set-up, decoding of sample blocks into millimetres, detection of
//! lost frames and samples from sequence numbers and device timestamps, heartbeats, and
//! reconnect with backoff.

use std::collections::VecDeque;
use std::time::{Duration, Instant};

use firmware_protocol::{
    encode, Calibration, Command, Decoder, DeviceInfo, FeedResult, Frame, Message, StatusFlags,
    MAX_FRAME_LEN, PROTOCOL_VERSION,
};
use tokio::io::{AsyncReadExt, AsyncWriteExt, WriteHalf};
use tokio::sync::mpsc;
use tokio_serial::SerialStream;

use super::port::{self, Backoff};
use super::regmap::Parity;
use super::sensors::{HeapGauge, Laser, GAUGE_CHANNEL, LASER_CHANNEL};
use super::{DeviceError, ErrorKind, Lifecycle};

const DEV: &str = "gateway";

/// Line and streaming settings of the gateway (from the bench config).
#[derive(Debug, Clone)]
pub struct GatewaySettings {
    pub path: String,
    pub baud_rate: u32,
    pub sample_rate_hz: u32,
    pub timeout: Duration,
    /// The laser on channel 0 (scaling from the device map).
    pub laser: Laser,
    /// The heap gauge on channel 1, streamed when present.
    pub heap_gauge: Option<HeapGauge>,
    /// How long a reconnect may keep trying.
    pub reconnect_budget: Duration,
}

/// Lost data found between two blocks.
#[derive(Debug, Clone, PartialEq)]
pub struct LostData {
    pub frames_lost: u16,
    /// Device time of the last sample before and the first sample after the hole, in s.
    pub from_s: f64,
    pub to_s: f64,
}

/// One sample block, converted.
#[derive(Debug, Clone)]
pub struct Batch {
    /// (device time s, trough displacement mm)
    pub displacement: Vec<(f64, f64)>,
    /// (device time s, heap height mm above the configured empty reading)
    pub heap: Vec<(f64, f64)>,
    /// The heap gauge's raw counts, one per `heap` row.
    pub heap_counts: Vec<u16>,
    /// The block's flags as the gateway sent them.
    pub flags: StatusFlags,
    /// Per channel: some sample sat at a rail of the ADC (count 0 or full scale), so the
    /// reading is clipped whether or not the gateway flagged it.
    pub at_rail: [bool; 2],
    pub lost: Option<LostData>,
    pub arrived: Instant,
}

// Not boxed: each frame is moved once, through a bounded channel.
#[allow(clippy::large_enum_variant)]
enum Incoming {
    /// A frame and the garbage bytes the decoder skipped before it.
    Frame(Frame, usize),
    Closed(String),
}

impl Drop for Gateway {
    fn drop(&mut self) {
        // The reader task holds the port's read half: without this it would keep the port
        // (opened exclusively) after the driver is gone.
        if let Some(r) = self.reader.take() {
            r.abort();
        }
    }
}

/// The gauge's calibration; without a gauge the map's default (never used).
fn gauge_calibration(s: &GatewaySettings, adc_bits: u8, full_scale_volts: f32) -> Calibration {
    match &s.heap_gauge {
        Some(g) => g.calibration(adc_bits, full_scale_volts),
        None => Calibration::hg_c1100(adc_bits, full_scale_volts),
    }
}

pub struct Gateway {
    s: GatewaySettings,
    writer: Option<WriteHalf<SerialStream>>,
    rx: Option<mpsc::Receiver<Incoming>>,
    reader: Option<tokio::task::JoinHandle<()>>,
    seq: u16,
    info: Option<DeviceInfo>,
    cal: [Calibration; 2],
    pending: VecDeque<Frame>,
    last_dev_seq: Option<u16>,
    last_sample_ns: Option<u64>,
    state: Lifecycle,
    reconnects: u32,
    skipped: u64,
}

impl Gateway {
    pub fn new(s: GatewaySettings) -> Self {
        let cal = [s.laser.calibration(12, 5.0), gauge_calibration(&s, 12, 5.0)];
        Self {
            s,
            writer: None,
            rx: None,
            reader: None,
            seq: 0,
            info: None,
            cal,
            pending: VecDeque::new(),
            last_dev_seq: None,
            last_sample_ns: None,
            state: Lifecycle::Disconnected,
            reconnects: 0,
            skipped: 0,
        }
    }

    pub fn state(&self) -> Lifecycle {
        self.state
    }

    pub fn info(&self) -> Option<&DeviceInfo> {
        self.info.as_ref()
    }

    pub fn reconnects(&self) -> u32 {
        self.reconnects
    }

    /// Bytes the decoder has discarded so far (line noise, corrupted frames).
    pub fn skipped_bytes(&self) -> u64 {
        self.skipped
    }

    /// Opens the port and does the version handshake.
    pub async fn connect(&mut self) -> Result<(), DeviceError> {
        self.close().await;
        let stream = port::open(DEV, &self.s.path, self.s.baud_rate, Parity::None, 1)?;
        let (mut rd, wr) = tokio::io::split(stream);
        let (tx, rx) = mpsc::channel(1024);
        self.reader = Some(tokio::spawn(async move {
            let mut dec = Decoder::<MAX_FRAME_LEN>::new();
            let mut buf = [0u8; 1024];
            loop {
                let n = match rd.read(&mut buf).await {
                    Ok(0) => {
                        let _ = tx.send(Incoming::Closed("end of file".into())).await;
                        return;
                    }
                    Ok(n) => n,
                    Err(e) => {
                        let _ = tx.send(Incoming::Closed(e.to_string())).await;
                        return;
                    }
                };
                let mut input = &buf[..n];
                loop {
                    match dec.feed(input) {
                        FeedResult::Consumed => break,
                        FeedResult::Frame {
                            frame,
                            skipped,
                            remaining,
                        } => {
                            input = remaining;
                            if tx.send(Incoming::Frame(frame, skipped)).await.is_err() {
                                return;
                            }
                        }
                        // The decoder resynchronises by itself; lost frames show as seq gaps.
                        FeedResult::Error { remaining, .. } => input = remaining,
                    }
                }
            }
        }));
        self.writer = Some(wr);
        self.rx = Some(rx);
        self.last_dev_seq = None;
        let seq = self
            .send(Message::Hello {
                protocol_version: PROTOCOL_VERSION,
            })
            .await?;
        let reply = self.wait_reply(seq, "hello").await?;
        match reply {
            Message::HelloAck(info) if info.protocol_version == PROTOCOL_VERSION => {
                let fs = info.full_scale_volts();
                self.cal = [
                    self.s.laser.calibration(info.adc_bits, fs),
                    gauge_calibration(&self.s, info.adc_bits, fs),
                ];
                self.info = Some(info);
                self.state = Lifecycle::Connected;
                Ok(())
            }
            Message::HelloAck(info) => Err(DeviceError::new(
                ErrorKind::Protocol,
                DEV,
                format!(
                    "gateway speaks protocol {}, host speaks {PROTOCOL_VERSION}",
                    info.protocol_version
                ),
            )),
            other => Err(DeviceError::new(
                ErrorKind::Protocol,
                DEV,
                format!("hello refused: {other:?}"),
            )),
        }
    }

    /// Closes the port (its reader task too), so that it can be opened again.
    pub async fn disconnect(&mut self) {
        self.close().await;
    }

    /// Closes the port: both halves, so that it can be opened (exclusively) again.
    async fn close(&mut self) {
        self.mark_closed();
        if let Some(r) = self.reader.take() {
            r.abort();
            let _ = r.await;
        }
    }

    fn mark_closed(&mut self) {
        self.writer = None;
        self.rx = None;
        self.pending.clear();
        self.state = Lifecycle::Disconnected;
    }

    async fn send(&mut self, msg: Message) -> Result<u16, DeviceError> {
        let seq = self.seq;
        self.seq = self.seq.wrapping_add(1);
        let mut buf = [0u8; MAX_FRAME_LEN];
        let n = encode(&Frame::new(seq, msg), &mut buf)
            .map_err(|e| DeviceError::new(ErrorKind::Other, DEV, format!("encode: {e:?}")))?;
        let w = self
            .writer
            .as_mut()
            .ok_or_else(|| DeviceError::new(ErrorKind::Disconnected, DEV, "not connected"))?;
        match tokio::time::timeout(self.s.timeout, w.write_all(&buf[..n])).await {
            Err(_) => Err(DeviceError::timeout(DEV, "write", self.s.timeout)),
            Ok(Err(e)) => {
                let err = DeviceError::from_io(DEV, "write", &e);
                self.mark_closed();
                Err(err)
            }
            Ok(Ok(())) => Ok(seq),
        }
    }

    /// Waits for the reply to host frame `seq`, keeping sample blocks that arrive meanwhile.
    async fn wait_reply(&mut self, seq: u16, what: &str) -> Result<Message, DeviceError> {
        let deadline = tokio::time::Instant::now() + self.s.timeout;
        loop {
            let rx = self
                .rx
                .as_mut()
                .ok_or_else(|| DeviceError::new(ErrorKind::Disconnected, DEV, "not connected"))?;
            let item = match tokio::time::timeout_at(deadline, rx.recv()).await {
                Err(_) => return Err(DeviceError::timeout(DEV, what, self.s.timeout)),
                Ok(None) => return Err(self.closed("reader stopped")),
                Ok(Some(Incoming::Closed(why))) => return Err(self.closed(&why)),
                Ok(Some(Incoming::Frame(f, skipped))) => {
                    self.skipped += skipped as u64;
                    f
                }
            };
            // Every frame goes to `recv` in order, so that its sequence numbers count
            // lost frames only (a reply consumed here is not a hole in the stream).
            self.pending.push_back(item);
            match item.message {
                Message::HelloAck(_) => return Ok(item.message),
                Message::HeartbeatReply(r) if r.in_reply_to == seq => return Ok(item.message),
                Message::Ack { in_reply_to } | Message::Nack { in_reply_to, .. }
                    if in_reply_to == seq =>
                {
                    return Ok(item.message)
                }
                _ => {}
            }
        }
    }

    fn closed(&mut self, why: &str) -> DeviceError {
        self.mark_closed();
        DeviceError::new(ErrorKind::Disconnected, DEV, format!("line closed: {why}"))
    }

    async fn command(&mut self, cmd: Command) -> Result<(), DeviceError> {
        let seq = self.send(Message::Command(cmd)).await?;
        match self.wait_reply(seq, &format!("{cmd:?}")).await? {
            Message::Ack { .. } => Ok(()),
            Message::Nack { reason, .. } => Err(DeviceError::new(
                ErrorKind::DeviceFault,
                DEV,
                format!("{cmd:?} refused: {reason:?}"),
            )),
            other => Err(DeviceError::new(
                ErrorKind::Protocol,
                DEV,
                format!("unexpected reply {other:?}"),
            )),
        }
    }

    /// Sets the rate, tares the laser at rest (its present reading becomes 0 mm) and
    /// starts streaming. `Connected → Armed`. With `tare` it is a new recording: what
    /// was streamed before is dropped and the gap detection starts afresh; without (a
    /// reconnect), a hole since the last sample is reported.
    pub async fn start_streaming(&mut self, tare: bool) -> Result<(), DeviceError> {
        if self.state == Lifecycle::Disconnected {
            return Err(DeviceError::new(
                ErrorKind::InvalidState,
                DEV,
                "start streaming: not connected",
            ));
        }
        self.command(Command::StopStreaming).await?;
        if tare {
            // A new recording: blocks of the stream before the stop are not part of it,
            // and its first block is no gap after the last one.
            self.pending.clear();
            self.last_dev_seq = None;
            self.last_sample_ns = None;
        }
        self.command(Command::SetSampleRate {
            hz: self.s.sample_rate_hz,
        })
        .await?;
        if tare {
            self.command(Command::Zero { channel: 0 }).await?;
        }
        let mask = if self.s.heap_gauge.is_some() {
            0b11
        } else {
            0b01
        };
        self.command(Command::StartStreaming { channel_mask: mask })
            .await?;
        self.state = Lifecycle::Armed;
        Ok(())
    }

    pub async fn stop_streaming(&mut self) -> Result<(), DeviceError> {
        self.command(Command::StopStreaming).await?;
        self.state = Lifecycle::Connected;
        Ok(())
    }

    /// Liveness message; the device stops streaming if it hears nothing for 5 s.
    pub async fn heartbeat(&mut self, host_time_us: u64) -> Result<(), DeviceError> {
        self.send(Message::Command(Command::Heartbeat { host_time_us }))
            .await
            .map(|_| ())
    }

    /// Asks the gateway for its status (a heartbeat and its reply): its flags, its clock
    /// and whether it streams.
    pub async fn status(&mut self) -> Result<firmware_protocol::HeartbeatReply, DeviceError> {
        let seq = self
            .send(Message::Command(Command::Heartbeat { host_time_us: 0 }))
            .await?;
        match self.wait_reply(seq, "heartbeat").await? {
            Message::HeartbeatReply(r) => Ok(r),
            other => Err(DeviceError::new(
                ErrorKind::Protocol,
                DEV,
                format!("unexpected reply to a heartbeat: {other:?}"),
            )),
        }
    }

    /// The channel calibrations in use (from the device map and the handshake).
    pub fn calibrations(&self) -> [Calibration; 2] {
        self.cal
    }

    /// Reconnects with backoff and restarts streaming without a new tare.
    pub async fn reconnect(&mut self) -> Result<(), DeviceError> {
        let deadline = Instant::now() + self.s.reconnect_budget;
        let mut backoff = Backoff::default();
        loop {
            let r = match self.connect().await {
                Ok(()) => self.start_streaming(false).await,
                Err(e) => Err(e),
            };
            match r {
                Ok(()) => {
                    self.reconnects += 1;
                    return Ok(());
                }
                Err(e) if Instant::now() >= deadline => return Err(e),
                Err(_) => tokio::time::sleep(backoff.next_delay()).await,
            }
        }
    }

    /// The next sample block, or `None` if none arrived by `deadline`.
    pub async fn recv(
        &mut self,
        deadline: tokio::time::Instant,
    ) -> Result<Option<Batch>, DeviceError> {
        loop {
            let frame = if let Some(f) = self.pending.pop_front() {
                f
            } else {
                let rx = self.rx.as_mut().ok_or_else(|| {
                    DeviceError::new(ErrorKind::Disconnected, DEV, "not connected")
                })?;
                match tokio::time::timeout_at(deadline, rx.recv()).await {
                    Err(_) => return Ok(None),
                    Ok(None) => return Err(self.closed("reader stopped")),
                    Ok(Some(Incoming::Closed(why))) => return Err(self.closed(&why)),
                    Ok(Some(Incoming::Frame(f, skipped))) => {
                        self.skipped += skipped as u64;
                        f
                    }
                }
            };
            let lost_frames = match self.last_dev_seq {
                Some(prev) => frame.seq.wrapping_sub(prev).wrapping_sub(1),
                None => 0,
            };
            self.last_dev_seq = Some(frame.seq);
            if let Message::SampleBlock(block) = frame.message {
                return self.convert(&block, lost_frames).map(Some);
            }
        }
    }

    fn convert(
        &mut self,
        b: &firmware_protocol::SampleBlock,
        frames_lost: u16,
    ) -> Result<Batch, DeviceError> {
        let n = b.samples_per_channel();
        let interval = u64::from(b.sample_interval_ns());
        let first_ns = b.sample_time_ns(0);
        let mut lost = None;
        if let Some(prev) = self.last_sample_ns {
            if first_ns <= prev {
                return Err(DeviceError::new(
                    ErrorKind::DeviceFault,
                    DEV,
                    format!("device clock went back from {prev} ns to {first_ns} ns: the gateway restarted"),
                ));
            }
            if first_ns > prev + interval + interval / 2 || frames_lost > 0 {
                lost = Some(LostData {
                    frames_lost,
                    from_s: prev as f64 * 1e-9,
                    to_s: first_ns as f64 * 1e-9,
                });
            }
        }
        self.last_sample_ns = Some(b.sample_time_ns(n - 1));
        let t = |i: usize| b.sample_time_ns(i) as f64 * 1e-9;
        let mut at_rail = [false; 2];
        let displacement = match b.channel_counts(LASER_CHANNEL) {
            Some(c) => {
                let cal = self.cal[0];
                c.enumerate()
                    .map(|(i, v)| {
                        at_rail[0] |= v == 0 || v >= cal.max_count;
                        (t(i), f64::from(cal.counts_to_mm(v)))
                    })
                    .collect()
            }
            None => Vec::new(),
        };
        let (mut heap, mut heap_counts) = (Vec::new(), Vec::new());
        if let (Some(c), Some(g)) = (b.channel_counts(GAUGE_CHANNEL), &self.s.heap_gauge) {
            let cal = self.cal[1];
            for (i, v) in c.enumerate() {
                at_rail[1] |= v == 0 || v >= cal.max_count;
                heap.push((t(i), g.height_mm(f64::from(cal.counts_to_mm(v)))));
                heap_counts.push(v);
            }
        }
        Ok(Batch {
            displacement,
            heap,
            heap_counts,
            flags: b.status(),
            at_rail,
            lost,
            arrived: Instant::now(),
        })
    }
}
