//! Host driver for the HEV-50 exciter's control box: Modbus RTU over RS-485, with the
//! register map from config, an explicit timeout on every exchange, and reconnect with
//! backoff when the link drops (or a frame is corrupted, which leaves the RTU framer out
//! of step: reopening the port is the simplest way to resynchronise).

use std::time::{Duration, Instant};

use tokio_modbus::client::{Client, Context};
use tokio_modbus::{Request, Response, Slave};

use super::port::{self, Backoff};
use super::regmap::{RegisterMap, Table};
use super::{DeviceError, ErrorKind, Exciter, ExciterStatus, Lifecycle};
use crate::safety::Limits;

const DEV: &str = "hev50";

pub struct Hev50 {
    path: String,
    map: RegisterMap,
    limits: Limits,
    ctx: Option<Context>,
    state: Lifecycle,
    frequency_hz: f64,
    /// How long one exchange may spend reconnecting before it gives up.
    reconnect_budget: Duration,
    reconnects: u32,
    /// A run command may have reached the box and no stop has been acknowledged since.
    drive_commanded: bool,
}

/// What the box says it is (from the map's optional identity registers).
#[derive(Debug, Clone, PartialEq, Eq, Default)]
pub struct BoxIdentity {
    /// `major.minor`, or `None` where the map has no firmware register.
    pub firmware: Option<String>,
    pub device_id: Option<u16>,
}

impl Hev50 {
    pub fn new(path: impl Into<String>, map: RegisterMap, limits: Limits) -> Self {
        // Half the watchdog: a link that comes back that quickly keeps the box driving.
        let reconnect_budget = limits.watchdog_timeout() / 2;
        Self {
            path: path.into(),
            map,
            limits,
            ctx: None,
            state: Lifecycle::Disconnected,
            frequency_hz: 0.0,
            reconnect_budget,
            reconnects: 0,
            drive_commanded: false,
        }
    }

    pub fn port(&self) -> &str {
        &self.path
    }

    /// Whether the drive may be on: a run command was sent and no stop acknowledged
    /// since. Nothing to stop otherwise (e.g. when the port never opened).
    pub fn drive_may_be_on(&self) -> bool {
        self.drive_commanded
    }

    /// Reads the identity registers the map has.
    pub async fn identify(&mut self) -> Result<BoxIdentity, DeviceError> {
        let mut id = BoxIdentity::default();
        if let Some(r) = self.map.firmware_version.clone() {
            let v = self
                .read("read firmware version", r.table, r.address)
                .await?;
            id.firmware = Some(format!("{}.{}", v >> 8, v & 0xff));
        }
        if let Some(r) = self.map.device_id.clone() {
            id.device_id = Some(self.read("read device id", r.table, r.address).await?);
        }
        Ok(id)
    }

    /// How many times the link was reopened after a failure.
    pub fn reconnects(&self) -> u32 {
        self.reconnects
    }

    fn open(&mut self) -> Result<(), DeviceError> {
        let s = &self.map.serial;
        let stream = port::open(DEV, &self.path, s.baud_rate, s.parity, s.stop_bits)?;
        self.ctx = Some(tokio_modbus::client::rtu::attach_slave(
            stream,
            Slave(s.slave_id),
        ));
        Ok(())
    }

    /// Reopens the port with backoff within the reconnect budget.
    async fn reopen(&mut self) -> Result<(), DeviceError> {
        self.ctx = None;
        let deadline = Instant::now() + self.reconnect_budget;
        let mut backoff = Backoff::default();
        loop {
            match self.open() {
                Ok(()) => {
                    self.reconnects += 1;
                    return Ok(());
                }
                Err(e) if Instant::now() >= deadline => return Err(e),
                Err(_) => tokio::time::sleep(backoff.next_delay()).await,
            }
        }
    }

    /// One exchange with an explicit timeout. A link failure (a timeout, a lost port, a
    /// reply that does not answer the request, as a late reply to an earlier request is
    /// after a timeout) is retried after reopening the port, at least once and then for
    /// as long as the reconnect budget (half the watchdog) since the first failure lasts.
    async fn exchange<T>(&mut self, what: &str, op: Op) -> Result<T, DeviceError>
    where
        T: FromReply,
    {
        let mut deadline: Option<Instant> = None;
        loop {
            match self.exchange_once(what, &op).await {
                Ok(v) => return Ok(v),
                Err(e)
                    if matches!(
                        e.kind(),
                        ErrorKind::Timeout | ErrorKind::Disconnected | ErrorKind::Protocol
                    ) && deadline.is_none_or(|d| Instant::now() < d) =>
                {
                    deadline.get_or_insert_with(|| Instant::now() + self.reconnect_budget);
                    tracing::warn!("{e}; reopening the port");
                    self.reopen().await?;
                }
                Err(e) => return Err(e),
            }
        }
    }

    async fn exchange_once<T: FromReply>(&mut self, what: &str, op: &Op) -> Result<T, DeviceError> {
        if self.ctx.is_none() {
            self.open()?;
        }
        let timeout = self.map.timeout();
        let Some(ctx) = self.ctx.as_mut() else {
            return Err(DeviceError::new(
                ErrorKind::Disconnected,
                DEV,
                "port not open",
            ));
        };
        // Through `call`, so that the reply is checked here against the request:
        // tokio-modbus's `read_*`/`write_single_register` only debug-assert the count and
        // the echo (a panic in a debug build when a stale reply arrives after a corrupted
        // frame, nothing at all in release).
        let request = match *op {
            Op::Read(Table::Holding, addr, n) => Request::ReadHoldingRegisters(addr, n),
            Op::Read(Table::Input, addr, n) => Request::ReadInputRegisters(addr, n),
            Op::Write(addr, v) => Request::WriteSingleRegister(addr, v),
        };
        let fut = async {
            ctx.call(request)
                .await
                .map(|r| r.map(|rsp| reply_to(op, rsp)))
        };
        let result = match tokio::time::timeout(timeout, fut).await {
            Err(_) => Err(DeviceError::timeout(DEV, what, timeout)),
            Ok(Err(tokio_modbus::Error::Transport(e))) => Err(DeviceError::from_io(DEV, what, &e)),
            Ok(Err(tokio_modbus::Error::Protocol(e))) => Err(DeviceError::new(
                ErrorKind::Protocol,
                DEV,
                format!("{what}: {e}"),
            )),
            Ok(Ok(Err(code))) => Err(DeviceError::new(
                ErrorKind::DeviceFault,
                DEV,
                format!("{what}: the box answered with Modbus exception {code:?}"),
            )),
            Ok(Ok(Ok(Reply::Unexpected(m)))) => Err(DeviceError::new(
                ErrorKind::Protocol,
                DEV,
                format!("{what}: {m}"),
            )),
            Ok(Ok(Ok(reply))) => T::from_reply(reply, what),
        };
        if let Err(e) = &result {
            if e.kind() != ErrorKind::DeviceFault {
                // A half-read frame may sit in the codec's buffer: start clean next time.
                self.ctx = None;
            }
        }
        result
    }

    async fn read(&mut self, what: &str, table: Table, address: u16) -> Result<u16, DeviceError> {
        let words: Vec<u16> = self.exchange(what, Op::Read(table, address, 1)).await?;
        words.first().copied().ok_or_else(|| {
            DeviceError::new(ErrorKind::Protocol, DEV, format!("{what}: empty reply"))
        })
    }

    /// Reads three registers: in one request where they share a table within 16
    /// addresses (the status poll, as the shipped map has it), so that a late reply to an
    /// earlier single read, left on the line by a timeout, cannot pass for one of them
    /// (its length differs); one by one otherwise.
    async fn read_three(
        &mut self,
        a: (&str, Table, u16),
        b: (&str, Table, u16),
        c: (&str, Table, u16),
    ) -> Result<(u16, u16, u16), DeviceError> {
        let lo = a.2.min(b.2).min(c.2);
        let hi = a.2.max(b.2).max(c.2);
        if a.1 == b.1 && b.1 == c.1 && hi - lo < 16 {
            let n = hi - lo + 1;
            let words: Vec<u16> = self.exchange("poll", Op::Read(a.1, lo, n)).await?;
            let at = |addr: u16| words.get(usize::from(addr - lo)).copied();
            return match (at(a.2), at(b.2), at(c.2)) {
                (Some(x), Some(y), Some(z)) => Ok((x, y, z)),
                _ => Err(DeviceError::new(
                    ErrorKind::Protocol,
                    DEV,
                    "poll: short reply",
                )),
            };
        }
        Ok((
            self.read(a.0, a.1, a.2).await?,
            self.read(b.0, b.1, b.2).await?,
            self.read(c.0, c.1, c.2).await?,
        ))
    }

    async fn write(&mut self, what: &str, address: u16, value: u16) -> Result<(), DeviceError> {
        let () = self.exchange(what, Op::Write(address, value)).await?;
        Ok(())
    }

    async fn write_amplitude(&mut self, amplitude_mm: f64) -> Result<(), DeviceError> {
        let reg = &self.map.amplitude_setpoint;
        let raw = reg
            .encode("amplitude_setpoint", amplitude_mm)
            .map_err(|m| DeviceError::new(ErrorKind::OutOfRange, DEV, m))?;
        let addr = reg.address;
        self.write("write amplitude setpoint", addr, raw).await
    }

    fn require(&self, wanted: Lifecycle, action: &str) -> Result<(), DeviceError> {
        if self.state != wanted {
            return Err(DeviceError::new(
                ErrorKind::InvalidState,
                DEV,
                format!(
                    "cannot {action}: the exciter is {:?}, not {wanted:?}",
                    self.state
                ),
            ));
        }
        Ok(())
    }
}

#[derive(Debug, Clone, Copy)]
enum Op {
    Read(Table, u16, u16),
    Write(u16, u16),
}

/// What a reply means for the request `op`.
fn reply_to(op: &Op, rsp: Response) -> Reply {
    match (*op, rsp) {
        (Op::Read(Table::Holding, _, n), Response::ReadHoldingRegisters(w))
        | (Op::Read(Table::Input, _, n), Response::ReadInputRegisters(w))
            if w.len() == usize::from(n) =>
        {
            Reply::Words(w)
        }
        (Op::Write(addr, v), Response::WriteSingleRegister(a, w)) if (a, w) == (addr, v) => {
            Reply::Done
        }
        (op, other) => Reply::Unexpected(format!("the reply to {op:?} was {other:?}")),
    }
}

enum Reply {
    Words(Vec<u16>),
    Done,
    /// A well-formed reply that does not answer the request (e.g. a late reply to an
    /// earlier one): a protocol error, so the link is reopened and the request retried.
    Unexpected(String),
}

trait FromReply: Sized {
    fn from_reply(r: Reply, what: &str) -> Result<Self, DeviceError>;
}

impl FromReply for Vec<u16> {
    fn from_reply(r: Reply, what: &str) -> Result<Self, DeviceError> {
        match r {
            Reply::Words(w) => Ok(w),
            Reply::Done | Reply::Unexpected(_) => Err(DeviceError::new(
                ErrorKind::Protocol,
                DEV,
                format!("{what}: no data"),
            )),
        }
    }
}

impl FromReply for () {
    fn from_reply(_: Reply, _: &str) -> Result<Self, DeviceError> {
        Ok(())
    }
}

impl Exciter for Hev50 {
    fn state(&self) -> Lifecycle {
        self.state
    }

    async fn connect(&mut self) -> Result<(), DeviceError> {
        self.reopen().await?;
        let st = self.map.status.clone();
        self.read("read status", st.table, st.address).await?;
        self.state = Lifecycle::Connected;
        Ok(())
    }

    async fn arm(&mut self) -> Result<(), DeviceError> {
        self.require(Lifecycle::Connected, "arm")?;
        let wd = self.map.watchdog_timeout.clone();
        let raw = wd
            .encode("watchdog_timeout", self.limits.watchdog_timeout_ms as f64)
            .map_err(|m| DeviceError::new(ErrorKind::OutOfRange, DEV, m))?;
        self.write("write watchdog timeout", wd.address, raw)
            .await?;
        let back = self
            .read("read back watchdog timeout", Table::Holding, wd.address)
            .await?;
        if back != raw {
            return Err(DeviceError::new(
                ErrorKind::DeviceFault,
                DEV,
                format!("watchdog timeout reads back {back}, wrote {raw}"),
            ));
        }
        self.write_amplitude(0.0).await?;
        let status = self.poll().await?;
        if status.fault_code != 0 {
            return Err(DeviceError::new(
                ErrorKind::DeviceFault,
                DEV,
                format!("box reports fault code {} before arming", status.fault_code),
            ));
        }
        self.state = Lifecycle::Armed;
        Ok(())
    }

    async fn start(&mut self, frequency_hz: f64) -> Result<(), DeviceError> {
        self.require(Lifecycle::Armed, "start the drive")?;
        self.limits
            .check(0.0, frequency_hz)
            .map_err(|e| DeviceError::new(ErrorKind::OutOfRange, DEV, e.to_string()))?;
        let reg = self.map.frequency_setpoint.clone();
        let raw = reg
            .encode("frequency_setpoint", frequency_hz)
            .map_err(|m| DeviceError::new(ErrorKind::OutOfRange, DEV, m))?;
        self.write("write frequency setpoint", reg.address, raw)
            .await?;
        self.write_amplitude(0.0).await?;
        let run = self.map.run.clone();
        self.drive_commanded = true;
        self.write("write run", run.address, run.run_value).await?;
        self.frequency_hz = frequency_hz;
        self.state = Lifecycle::Driving;
        Ok(())
    }

    async fn set_amplitude(&mut self, amplitude_mm: f64) -> Result<(), DeviceError> {
        self.require(Lifecycle::Driving, "set the amplitude")?;
        self.limits
            .check(amplitude_mm, self.frequency_hz)
            .map_err(|e| DeviceError::new(ErrorKind::OutOfRange, DEV, e.to_string()))?;
        self.write_amplitude(amplitude_mm).await
    }

    async fn poll(&mut self) -> Result<ExciterStatus, DeviceError> {
        let (st, fc, cur) = (
            self.map.status.clone(),
            self.map.fault_code.clone(),
            self.map.drive_current.clone(),
        );
        let (status, fault_code, current) = self
            .read_three(
                ("read status", st.table, st.address),
                ("read fault code", fc.table, fc.address),
                ("read drive current", cur.table, cur.address),
            )
            .await?;
        let bit = |b: u8| status & (1 << b) != 0;
        let s = ExciterStatus {
            driving: bit(st.driving_bit),
            fault_code,
            watchdog_tripped: bit(st.watchdog_bit),
            drive_current_a: cur.decode(current),
        };
        if self.state == Lifecycle::Driving && !s.driving {
            // The box stopped by itself (watchdog, fault or reboot): we are no longer driving.
            self.state = Lifecycle::Connected;
            return Err(DeviceError::new(
                ErrorKind::DeviceFault,
                DEV,
                format!(
                    "the box stopped driving (fault code {}, watchdog tripped: {})",
                    s.fault_code, s.watchdog_tripped
                ),
            ));
        }
        Ok(s)
    }

    async fn stop(&mut self) -> Result<(), DeviceError> {
        self.require(Lifecycle::Driving, "stop the drive")?;
        self.write_amplitude(0.0).await?;
        let run = self.map.run.clone();
        self.write("write stop", run.address, run.stop_value)
            .await?;
        self.drive_commanded = false;
        self.state = Lifecycle::Armed;
        Ok(())
    }

    async fn emergency_stop(&mut self) -> Result<(), DeviceError> {
        let run = self.map.run.clone();
        // Stop first: it is the write that matters if only one gets through.
        let stop = self.write("write stop", run.address, run.stop_value).await;
        let zero = self.write_amplitude(0.0).await;
        if self.state == Lifecycle::Driving {
            self.state = Lifecycle::Connected;
        }
        if stop.is_ok() {
            self.drive_commanded = false;
        }
        stop.and(zero)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_reply_that_does_not_answer_the_request_is_not_taken() {
        // the echo of the write asked for, and a late echo of an earlier write
        let ok = reply_to(&Op::Write(3, 280), Response::WriteSingleRegister(3, 280));
        assert!(matches!(ok, Reply::Done));
        let stale = reply_to(&Op::Write(3, 280), Response::WriteSingleRegister(3, 260));
        assert!(matches!(stale, Reply::Unexpected(ref m) if m.contains("260")));
        // a read answered with the wrong count, or by the other table
        let read = Op::Read(Table::Holding, 7, 2);
        assert!(matches!(
            reply_to(&read, Response::ReadHoldingRegisters(vec![1, 2])),
            Reply::Words(ref w) if w == &[1, 2]
        ));
        assert!(matches!(
            reply_to(&read, Response::ReadHoldingRegisters(vec![1])),
            Reply::Unexpected(_)
        ));
        assert!(matches!(
            reply_to(&read, Response::ReadInputRegisters(vec![1, 2])),
            Reply::Unexpected(_)
        ));
    }
}
