//! Crash-safe recording: samples go through a bounded queue to a writer thread that
//! writes them to disk as they arrive and flushes at least every 100 ms (and `fsync`s
//! every second). After `kill -9` the files read back up to the last flush. A full queue
//! is an overrun: it is reported as an error to the producer and as an event in the
//! record, never dropped silently.

use std::fs::File;
use std::io::Write;
use std::path::{Path, PathBuf};
use std::sync::mpsc::{sync_channel, Receiver, RecvTimeoutError, SyncSender, TrySendError};
use std::thread::JoinHandle;
use std::time::{Duration, Instant};

use super::run_toml::RunToml;

/// Longest time a sample may sit in memory before it is written to the OS.
pub const FLUSH_INTERVAL: Duration = Duration::from_millis(100);
const SYNC_INTERVAL: Duration = Duration::from_secs(1);
/// Queue depth in items: ~6 s of a 10 kHz laser, so a slow disk has slack.
pub const QUEUE_CAPACITY: usize = 65_536;

#[derive(Debug, thiserror::Error)]
pub enum WriteError {
    #[error("{path}: {source}")]
    Io {
        path: PathBuf,
        source: std::io::Error,
    },
    #[error("{0}: cannot serialise run.toml: {1}")]
    Toml(PathBuf, String),
    #[error("record queue overrun: the disk writer fell {0} items behind")]
    Overrun(usize),
    #[error("the record writer thread has stopped")]
    WriterGone,
}

enum Item {
    Displacement(f64, f64),
    Heap(f64, f64),
    Event(f64, String, String),
}

/// Creates a run folder and owns its writer thread.
pub struct RecordWriter {
    dir: PathBuf,
    join: Option<JoinHandle<Result<u64, WriteError>>>,
}

/// Cheap, cloneable handle producers push samples and events through.
#[derive(Clone)]
pub struct Recorder {
    tx: SyncSender<Item>,
}

fn io_err(path: &Path) -> impl FnOnce(std::io::Error) -> WriteError + '_ {
    move |source| WriteError::Io {
        path: path.to_path_buf(),
        source,
    }
}

impl RecordWriter {
    /// Creates `dir` (which must not exist yet, so no run is overwritten), writes
    /// `run.toml` and the CSV headers, and starts the writer thread.
    pub fn create(dir: &Path, run: &RunToml) -> Result<(Self, Recorder), WriteError> {
        Self::create_with_capacity(dir, run, QUEUE_CAPACITY)
    }

    pub fn create_with_capacity(
        dir: &Path,
        run: &RunToml,
        capacity: usize,
    ) -> Result<(Self, Recorder), WriteError> {
        if let Some(parent) = dir.parent() {
            std::fs::create_dir_all(parent).map_err(io_err(parent))?;
        }
        std::fs::create_dir(dir).map_err(io_err(dir))?;
        let toml_path = dir.join("run.toml");
        let text =
            toml::to_string(run).map_err(|e| WriteError::Toml(toml_path.clone(), e.to_string()))?;
        std::fs::write(&toml_path, text).map_err(io_err(&toml_path))?;
        let mut files = Files::open(dir)?;
        files.flush_all()?;
        let (tx, rx) = sync_channel(capacity);
        let join = std::thread::Builder::new()
            .name("record-writer".into())
            .spawn(move || files.run(rx))
            .map_err(io_err(dir))?;
        Ok((
            Self {
                dir: dir.to_path_buf(),
                join: Some(join),
            },
            Recorder { tx },
        ))
    }

    pub fn dir(&self) -> &Path {
        &self.dir
    }

    /// Waits for every queued item to be written and synced; returns the item count.
    /// All `Recorder` clones must have been dropped first.
    pub fn finish(mut self) -> Result<u64, WriteError> {
        match self.join.take() {
            Some(j) => j.join().map_err(|_| WriteError::WriterGone)?,
            None => Ok(0),
        }
    }
}

impl Recorder {
    fn push(&self, item: Item) -> Result<(), WriteError> {
        match self.tx.try_send(item) {
            Ok(()) => Ok(()),
            Err(TrySendError::Full(item)) => {
                // Block for the overrun notice itself: it must reach the record.
                let t = match &item {
                    Item::Displacement(t, _) | Item::Heap(t, _) | Item::Event(t, _, _) => *t,
                };
                let _ = self.tx.send(Item::Event(
                    t,
                    "overrun".into(),
                    "record queue full: samples from here on were not recorded".into(),
                ));
                Err(WriteError::Overrun(QUEUE_CAPACITY))
            }
            Err(TrySendError::Disconnected(_)) => Err(WriteError::WriterGone),
        }
    }

    pub fn displacement(&self, t_s: f64, x_mm: f64) -> Result<(), WriteError> {
        self.push(Item::Displacement(t_s, x_mm))
    }

    pub fn heap(&self, t_s: f64, h_mm: f64) -> Result<(), WriteError> {
        self.push(Item::Heap(t_s, h_mm))
    }

    pub fn event(&self, t_s: f64, kind: &str, detail: &str) -> Result<(), WriteError> {
        self.push(Item::Event(t_s, kind.into(), detail.into()))
    }
}

/// A file and the complete rows not yet written to it. Rows are only ever written whole,
/// in one `write_all` per flush; a SIGKILL in the middle of that write can still cut its
/// last row short, which the reader then leaves out and reports (`record::Torn`).
struct RowFile {
    path: PathBuf,
    file: File,
    pending: Vec<u8>,
}

impl RowFile {
    fn create(path: PathBuf) -> Result<Self, WriteError> {
        let file = File::create(&path).map_err(io_err(&path))?;
        Ok(Self {
            path,
            file,
            pending: Vec::with_capacity(64 * 1024),
        })
    }

    fn flush(&mut self) -> Result<(), WriteError> {
        if !self.pending.is_empty() {
            self.file
                .write_all(&self.pending)
                .map_err(io_err(&self.path))?;
            self.pending.clear();
        }
        Ok(())
    }

    fn sync(&mut self) -> Result<(), WriteError> {
        self.flush()?;
        self.file.sync_data().map_err(io_err(&self.path))
    }
}

struct Files {
    displacement: RowFile,
    heap: RowFile,
    /// Event rows go through the csv crate, which quotes details with commas or quotes.
    events: RowFile,
}

impl Files {
    fn open(dir: &Path) -> Result<Self, WriteError> {
        let mut f = Self {
            displacement: RowFile::create(dir.join("displacement.csv"))?,
            heap: RowFile::create(dir.join("heap.csv"))?,
            events: RowFile::create(dir.join("events.csv"))?,
        };
        f.displacement.pending.extend_from_slice(b"t_s,x_mm\n");
        f.heap.pending.extend_from_slice(b"t_s,h_mm\n");
        f.event_row(super::EVENTS_HEADER.map(String::from))?;
        Ok(f)
    }

    fn event_row(&mut self, row: [String; 3]) -> Result<(), WriteError> {
        let path = self.events.path.clone();
        let err = |e: std::io::Error| WriteError::Io {
            path: path.clone(),
            source: e,
        };
        let mut w = csv::Writer::from_writer(Vec::new());
        w.write_record(&row).map_err(|e| err(e.into()))?;
        let bytes = w.into_inner().map_err(|e| err(e.into_error()))?;
        self.events.pending.extend_from_slice(&bytes);
        Ok(())
    }

    fn write(&mut self, item: Item) -> Result<(), WriteError> {
        match item {
            Item::Displacement(t, x) => {
                let _ = writeln!(self.displacement.pending, "{t:.7},{x:.5}");
            }
            Item::Heap(t, h) => {
                let _ = writeln!(self.heap.pending, "{t:.4},{h:.4}");
            }
            Item::Event(t, kind, detail) => self.event_row([format!("{t:.6}"), kind, detail])?,
        }
        Ok(())
    }

    fn flush_all(&mut self) -> Result<(), WriteError> {
        self.displacement.flush()?;
        self.heap.flush()?;
        self.events.flush()
    }

    fn sync_all(&mut self) -> Result<(), WriteError> {
        self.displacement.sync()?;
        self.heap.sync()?;
        self.events.sync()
    }

    fn run(mut self, rx: Receiver<Item>) -> Result<u64, WriteError> {
        let mut count = 0u64;
        let mut last_flush = Instant::now();
        let mut last_sync = Instant::now();
        loop {
            let wait = FLUSH_INTERVAL.saturating_sub(last_flush.elapsed());
            match rx.recv_timeout(wait) {
                Ok(item) => {
                    self.write(item)?;
                    count += 1;
                }
                Err(RecvTimeoutError::Timeout) => {}
                Err(RecvTimeoutError::Disconnected) => break,
            }
            if last_flush.elapsed() >= FLUSH_INTERVAL {
                self.flush_all()?;
                last_flush = Instant::now();
            }
            if last_sync.elapsed() >= SYNC_INTERVAL {
                self.sync_all()?;
                last_sync = Instant::now();
            }
        }
        self.sync_all()?;
        Ok(count)
    }
}
