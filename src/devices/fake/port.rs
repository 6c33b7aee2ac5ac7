//! The simulator's end of a serial line: the master side of a pseudo-terminal pair whose
//! slave path the host opens (through a stable symlink, like `/dev/serial/by-id/...`), or
//! a given device path such as one end of a null-modem cable.
//!
//! A simulated disconnect closes the master, so the host reads EIO / end-of-file exactly
//! as when a USB-serial adapter is pulled, then opens a fresh pair behind the same link.

use std::io;
use std::path::{Path, PathBuf};

use serialport::SerialPort as _;
use tokio_serial::{SerialPortBuilderExt, SerialStream};

/// Where the simulator's side of a line comes from.
#[derive(Debug, Clone)]
pub enum PortSpec {
    /// A new pty pair; the host's path is a symlink at `link` (if given) to the slave.
    Pty { link: Option<PathBuf> },
    /// An existing serial device opened by path.
    Path { path: String, baud_rate: u32 },
}

pub struct SimPort {
    spec: PortSpec,
    stream: Option<SerialStream>,
    slave_path: Option<String>,
}

impl SimPort {
    pub fn open(spec: PortSpec) -> io::Result<Self> {
        let mut p = Self {
            spec,
            stream: None,
            slave_path: None,
        };
        p.reopen()?;
        Ok(p)
    }

    /// The path the host side should open.
    pub fn host_path(&self) -> String {
        match &self.spec {
            PortSpec::Pty { link: Some(l) } => l.display().to_string(),
            PortSpec::Pty { link: None } => self.slave_path.clone().unwrap_or_default(),
            PortSpec::Path { path, .. } => path.clone(),
        }
    }

    pub fn stream(&mut self) -> Option<&mut SerialStream> {
        self.stream.as_mut()
    }

    pub fn is_open(&self) -> bool {
        self.stream.is_some()
    }

    /// Closes the line: the host sees the device vanish.
    pub fn close(&mut self) {
        self.stream = None;
        if let PortSpec::Pty { link: Some(l) } = &self.spec {
            let _ = std::fs::remove_file(l);
        }
    }

    pub fn reopen(&mut self) -> io::Result<()> {
        self.close();
        match &self.spec {
            PortSpec::Pty { link } => {
                let (master, slave) = serialport::TTYPort::pair().map_err(io::Error::other)?;
                let name = slave
                    .name()
                    .ok_or_else(|| io::Error::other("pty slave has no name"))?;
                // The slave fd is dropped so that the host is its only opener; while no one
                // has it open the master reads EIO, which the device loops treat as "no peer".
                drop(slave);
                if let Some(l) = link {
                    replace_symlink(Path::new(&name), l)?;
                }
                self.slave_path = Some(name);
                self.stream = Some(SerialStream::try_from(master).map_err(io::Error::other)?);
            }
            PortSpec::Path { path, baud_rate } => {
                self.stream = Some(
                    tokio_serial::new(path, *baud_rate)
                        .open_native_async()
                        .map_err(io::Error::other)?,
                );
            }
        }
        Ok(())
    }
}

impl Drop for SimPort {
    fn drop(&mut self) {
        self.close();
    }
}

fn replace_symlink(target: &Path, link: &Path) -> io::Result<()> {
    let tmp = link.with_extension("tmp-link");
    let _ = std::fs::remove_file(&tmp);
    std::os::unix::fs::symlink(target, &tmp)?;
    std::fs::rename(&tmp, link)
}

/// True for the errors a pty master reports while no host has the slave open.
pub fn is_no_peer(e: &io::Error) -> bool {
    matches!(e.raw_os_error(), Some(5)) // EIO
}
