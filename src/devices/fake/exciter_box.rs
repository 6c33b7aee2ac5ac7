//! The simulated HEV-50 control box: a real Modbus RTU server (tokio-modbus) serving the
//! register map from config, a first-order amplitude response to setpoints, and the
//! comms-loss watchdog. The server sits behind a relay so that faults can be applied to
//! the bytes on the host's line (garbage, CRC errors, stalls, disconnects).

use std::collections::HashMap;
use std::future::{ready, Ready};
use std::sync::{Arc, Mutex, MutexGuard};
use std::time::{Duration, Instant};

use tokio::io::{AsyncReadExt, AsyncWriteExt};
use tokio::sync::mpsc;
use tokio_modbus::{ExceptionCode, Request, Response, SlaveRequest};
use tokio_serial::SerialStream;

use super::faults::{Fault, Rng};
use super::port::{is_no_peer, SimPort};
use crate::devices::regmap::{RegisterMap, Table};

/// Fault code the box reports after its watchdog stopped the drive.
pub const FAULT_WATCHDOG: u16 = 0x0010;
/// Time constant of the exciter's amplitude response to a setpoint change.
pub const RESPONSE_TAU: Duration = Duration::from_millis(20);
/// What the fake box reports in its identity registers: firmware 1.2, serial 20560.
pub const FIRMWARE_VERSION: u16 = 0x0102;
pub const DEVICE_ID: u16 = 20_560;
/// How long the box stays silent while it reboots.
pub const BOOT_TIME: Duration = Duration::from_millis(150);

/// The box's state, shared with the simulated gateway (the sensor sees what the exciter does).
#[derive(Debug, Clone)]
pub struct BoxState {
    pub running: bool,
    pub frequency_set_hz: f64,
    pub amplitude_set_mm: f64,
    pub watchdog_ms: u64,
    pub watchdog_tripped: bool,
    pub fault_code: u16,
    /// Actual vibration amplitude of the trough.
    pub amplitude_mm: f64,
    pub frequency_hz: f64,
    pub last_request: Instant,
    last_tick: Instant,
    /// Drive on/off transitions, for tests and logs: (when, on?, why).
    pub history: Vec<(Instant, bool, &'static str)>,
}

impl BoxState {
    fn power_on() -> Self {
        let now = Instant::now();
        Self {
            running: false,
            frequency_set_hz: 0.0,
            amplitude_set_mm: 0.0,
            watchdog_ms: 0,
            watchdog_tripped: false,
            fault_code: 0,
            amplitude_mm: 0.0,
            frequency_hz: 0.0,
            last_request: now,
            last_tick: now,
            history: Vec::new(),
        }
    }

    fn set_running(&mut self, on: bool, why: &'static str) {
        if self.running != on {
            self.running = on;
            self.history.push((Instant::now(), on, why));
        }
    }

    /// Advances the model to `now`: watchdog first, then the amplitude response.
    pub fn tick(&mut self, now: Instant) {
        if self.running
            && self.watchdog_ms > 0
            && now.duration_since(self.last_request) > Duration::from_millis(self.watchdog_ms)
        {
            self.set_running(false, "watchdog");
            self.watchdog_tripped = true;
            self.fault_code = FAULT_WATCHDOG;
        }
        let dt = now.saturating_duration_since(self.last_tick).as_secs_f64();
        self.last_tick = now;
        let target = if self.running {
            self.amplitude_set_mm
        } else {
            0.0
        };
        let k = 1.0 - (-dt / RESPONSE_TAU.as_secs_f64()).exp();
        self.amplitude_mm += (target - self.amplitude_mm) * k;
        self.frequency_hz = self.frequency_set_hz;
    }
}

/// Handle on a running simulated box: its state and a way to inject faults.
#[derive(Clone)]
pub struct BoxHandle {
    state: Arc<Mutex<BoxState>>,
    faults: mpsc::UnboundedSender<Fault>,
    host_path: Arc<Mutex<String>>,
}

impl BoxHandle {
    pub fn state(&self) -> MutexGuard<'_, BoxState> {
        // A poisoned lock only means a panicking test thread; the state is still readable.
        self.state.lock().unwrap_or_else(|p| p.into_inner())
    }

    pub fn shared_state(&self) -> Arc<Mutex<BoxState>> {
        self.state.clone()
    }

    pub fn inject(&self, fault: Fault) {
        let _ = self.faults.send(fault);
    }

    pub fn host_path(&self) -> String {
        self.host_path.lock().map(|p| p.clone()).unwrap_or_default()
    }
}

/// Starts the simulated box on `port`; returns at once, the box runs on the runtime.
pub fn spawn(port: SimPort, map: RegisterMap) -> std::io::Result<BoxHandle> {
    let state = Arc::new(Mutex::new(BoxState::power_on()));
    let (tx, rx) = mpsc::unbounded_channel();
    let host_path = Arc::new(Mutex::new(port.host_path()));
    let handle = BoxHandle {
        state: state.clone(),
        faults: tx,
        host_path,
    };
    let ticker = state.clone();
    tokio::spawn(async move {
        let mut iv = tokio::time::interval(Duration::from_millis(1));
        loop {
            iv.tick().await;
            lock(&ticker).tick(Instant::now());
        }
    });
    tokio::spawn(relay(port, map, state, rx));
    Ok(handle)
}

fn lock(s: &Mutex<BoxState>) -> MutexGuard<'_, BoxState> {
    s.lock().unwrap_or_else(|p| p.into_inner())
}

struct BoxService {
    state: Arc<Mutex<BoxState>>,
    map: Arc<RegisterMap>,
}

impl tokio_modbus::server::Service for BoxService {
    type Request = SlaveRequest<'static>;
    type Response = Option<Response>;
    type Exception = ExceptionCode;
    type Future = Ready<Result<Self::Response, Self::Exception>>;

    fn call(&self, req: Self::Request) -> Self::Future {
        if req.slave != self.map.serial.slave_id {
            return ready(Ok(None)); // addressed to another device on the bus
        }
        let mut st = lock(&self.state);
        st.last_request = Instant::now();
        ready(handle_request(&self.map, &mut st, req.request).map(Some))
    }
}

fn handle_request(
    map: &RegisterMap,
    st: &mut BoxState,
    req: Request<'_>,
) -> Result<Response, ExceptionCode> {
    match req {
        Request::ReadHoldingRegisters(a, n) => {
            read_range(map, st, Table::Holding, a, n).map(Response::ReadHoldingRegisters)
        }
        Request::ReadInputRegisters(a, n) => {
            read_range(map, st, Table::Input, a, n).map(Response::ReadInputRegisters)
        }
        Request::WriteSingleRegister(a, v) => {
            write_reg(map, st, a, v)?;
            Ok(Response::WriteSingleRegister(a, v))
        }
        Request::WriteMultipleRegisters(a, words) => {
            for (i, v) in words.iter().enumerate() {
                write_reg(map, st, a.wrapping_add(i as u16), *v)?;
            }
            Ok(Response::WriteMultipleRegisters(a, words.len() as u16))
        }
        _ => Err(ExceptionCode::IllegalFunction),
    }
}

fn read_range(
    map: &RegisterMap,
    st: &BoxState,
    table: Table,
    addr: u16,
    n: u16,
) -> Result<Vec<u16>, ExceptionCode> {
    (0..n)
        .map(|i| read_reg(map, st, table, addr.wrapping_add(i)))
        .collect()
}

fn read_reg(
    map: &RegisterMap,
    st: &BoxState,
    table: Table,
    addr: u16,
) -> Result<u16, ExceptionCode> {
    let regs: HashMap<(Table, u16), &str> = map
        .registers()
        .into_iter()
        .map(|(n, t, a)| ((t, a), n))
        .collect();
    let enc = |v: f64, scale: f64| (v / scale).round().clamp(0.0, f64::from(u16::MAX)) as u16;
    let name = regs
        .get(&(table, addr))
        .ok_or(ExceptionCode::IllegalDataAddress)?;
    Ok(match *name {
        "frequency_setpoint" => enc(st.frequency_set_hz, map.frequency_setpoint.scale),
        "amplitude_setpoint" => enc(st.amplitude_set_mm, map.amplitude_setpoint.scale),
        "run" => {
            if st.running {
                map.run.run_value
            } else {
                map.run.stop_value
            }
        }
        "watchdog_timeout" => enc(st.watchdog_ms as f64, map.watchdog_timeout.scale),
        "status" => {
            let s = &map.status;
            let bit = |on: bool, b: u8| if on { 1u16 << b } else { 0 };
            bit(st.running, s.driving_bit)
                | bit(st.fault_code != 0, s.fault_bit)
                | bit(st.watchdog_tripped, s.watchdog_bit)
        }
        "fault_code" => st.fault_code,
        "firmware_version" => FIRMWARE_VERSION,
        "device_id" => DEVICE_ID,
        // A coil current roughly proportional to the force amplitude, m A ω².
        "drive_current" => {
            let w = 2.0 * std::f64::consts::PI * st.frequency_hz;
            enc(
                0.02 * st.amplitude_mm * w * w / 1000.0,
                map.drive_current.scale,
            )
        }
        _ => return Err(ExceptionCode::IllegalDataAddress),
    })
}

fn write_reg(map: &RegisterMap, st: &mut BoxState, addr: u16, v: u16) -> Result<(), ExceptionCode> {
    if addr == map.frequency_setpoint.address {
        st.frequency_set_hz = map.frequency_setpoint.decode(v);
    } else if addr == map.amplitude_setpoint.address {
        st.amplitude_set_mm = map.amplitude_setpoint.decode(v);
    } else if addr == map.watchdog_timeout.address {
        st.watchdog_ms = map.watchdog_timeout.decode(v).round() as u64;
    } else if addr == map.run.address {
        if v == map.run.run_value {
            // Starting again acknowledges a watchdog trip; other faults block the start.
            if st.fault_code != 0 && st.fault_code != FAULT_WATCHDOG {
                return Err(ExceptionCode::ServerDeviceFailure);
            }
            st.fault_code = 0;
            st.watchdog_tripped = false;
            st.set_running(true, "host");
        } else if v == map.run.stop_value {
            st.set_running(false, "host");
        } else {
            return Err(ExceptionCode::IllegalDataValue);
        }
    } else {
        return Err(ExceptionCode::IllegalDataAddress);
    }
    Ok(())
}

/// Copies bytes between the host's line and the Modbus server, applying faults on the way.
async fn relay(
    mut port: SimPort,
    map: RegisterMap,
    state: Arc<Mutex<BoxState>>,
    mut faults: mpsc::UnboundedReceiver<Fault>,
) {
    let map = Arc::new(map);
    let mut rng = Rng::new(0xB0C5);
    let (mut corrupt, mut garbage) = (0u32, 0usize);
    let mut stalled_until: Option<Instant> = None;
    loop {
        let Ok((mut inner, server_end)) = SerialStream::pair() else {
            tracing::error!("simulated box: cannot open its internal pty pair");
            return;
        };
        let service = BoxService {
            state: state.clone(),
            map: map.clone(),
        };
        let mut server =
            tokio::spawn(tokio_modbus::server::rtu::Server::new(server_end).serve_forever(service));
        let (mut from_host, mut from_server) = ([0u8; 512], [0u8; 512]);
        loop {
            let stalled = stalled_until.is_some_and(|t| Instant::now() < t);
            let ev = match port.stream() {
                None => {
                    tokio::time::sleep(Duration::from_millis(5)).await;
                    continue;
                }
                Some(ext) => tokio::select! {
                    r = ext.read(&mut from_host) => Ev::Host(r),
                    r = inner.read(&mut from_server) => Ev::Server(r),
                    f = faults.recv() => Ev::Fault(f),
                    _ = &mut server => Ev::ServerDied,
                },
            };
            match ev {
                Ev::Host(Ok(n)) if n > 0 => {
                    if !stalled {
                        let _ = inner.write_all(&from_host[..n]).await;
                    }
                }
                Ev::Host(Err(e)) if !is_no_peer(&e) => {
                    tracing::warn!("simulated box: line error {e}");
                    tokio::time::sleep(Duration::from_millis(5)).await;
                }
                // End-of-file or EIO: no host has the line open right now.
                Ev::Host(_) => tokio::time::sleep(Duration::from_millis(5)).await,
                Ev::Server(Err(_)) | Ev::ServerDied => break,
                Ev::Server(Ok(n)) => {
                    if stalled {
                        continue;
                    }
                    let Some(ext) = port.stream() else { continue };
                    if garbage > 0 {
                        let junk: Vec<u8> = (0..garbage).map(|_| rng.next_u64() as u8).collect();
                        let _ = ext.write_all(&junk).await;
                        garbage = 0;
                    }
                    let frame = &mut from_server[..n];
                    if corrupt > 0 && n > 0 {
                        frame[n - 1] ^= 0x5A;
                        corrupt -= 1;
                    }
                    let _ = ext.write_all(frame).await;
                }
                Ev::Fault(None) => return,
                Ev::Fault(Some(f)) => match f {
                    Fault::Garbage { bytes } => garbage = bytes,
                    Fault::CorruptCrc => corrupt += 1,
                    Fault::Stall { for_ms } => {
                        stalled_until = Some(Instant::now() + Fault::duration(for_ms));
                    }
                    Fault::Disconnect { for_ms } => {
                        port.close();
                        tokio::time::sleep(Fault::duration(for_ms)).await;
                        if let Err(e) = port.reopen() {
                            tracing::error!("simulated box: cannot reopen its line: {e}");
                        }
                        // A pulled cable loses the replies that were on their way.
                        while let Ok(Ok(n)) = tokio::time::timeout(
                            Duration::from_millis(2),
                            inner.read(&mut from_server),
                        )
                        .await
                        {
                            if n == 0 {
                                break;
                            }
                        }
                    }
                    Fault::Reboot => {
                        let mut st = lock(&state);
                        let history = std::mem::take(&mut st.history);
                        *st = BoxState::power_on();
                        st.history = history;
                        st.history.push((Instant::now(), false, "reboot"));
                        stalled_until = Some(Instant::now() + BOOT_TIME);
                    }
                    Fault::SensorAlarm { .. } => {}
                },
            }
        }
        tracing::warn!("simulated box: Modbus server stopped; restarting it");
        server.abort();
    }
}

enum Ev {
    Host(std::io::Result<usize>),
    Server(std::io::Result<usize>),
    Fault(Option<Fault>),
    ServerDied,
}
