//! How a recipe is asked to stop: gracefully (finish the setpoint under way, ramp down,
//! record no more setpoints) or at once (the host's e-stop). The first Ctrl-C asks for the
//! graceful stop, a second one for the immediate stop; SIGTERM and SIGHUP (a shutdown, a
//! closed terminal) stop at once, as the process may be gone soon after.

use std::sync::atomic::{AtomicU8, Ordering};
use std::sync::{Arc, Mutex};

/// How far a stop request goes.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord)]
pub enum StopLevel {
    /// Run the recipe to its end.
    None,
    /// Finish the setpoint under way (hold to its end, ramp down), then end the recipe.
    Finish,
    /// Stop the drive now: the host's e-stop.
    Now,
}

#[derive(Debug, Default)]
struct Inner {
    level: AtomicU8,
    reason: Mutex<String>,
    notify: tokio::sync::Notify,
}

/// A cloneable stop switch shared by the signal handlers and the run.
#[derive(Debug, Clone, Default)]
pub struct StopControl(Arc<Inner>);

impl StopControl {
    pub fn new() -> Self {
        Self::default()
    }

    pub fn level(&self) -> StopLevel {
        match self.0.level.load(Ordering::SeqCst) {
            0 => StopLevel::None,
            1 => StopLevel::Finish,
            _ => StopLevel::Now,
        }
    }

    /// What asked for the stop (e.g. `Ctrl-C`, `SIGTERM`); empty if nothing did.
    pub fn reason(&self) -> String {
        self.0.reason.lock().map(|r| r.clone()).unwrap_or_default()
    }

    /// Raises the stop to `level` (a stop is never lowered) because of `why`.
    pub fn request(&self, level: StopLevel, why: &str) {
        let new = match level {
            StopLevel::None => return,
            StopLevel::Finish => 1,
            StopLevel::Now => 2,
        };
        let old = self.0.level.fetch_max(new, Ordering::SeqCst);
        if new > old {
            if let Ok(mut r) = self.0.reason.lock() {
                *r = why.to_string();
            }
        }
        self.0.notify.notify_waiters();
    }

    /// Ctrl-C: the first asks for the graceful stop, any later one for the immediate stop.
    /// Returns the level now in force.
    pub fn interrupt(&self, why: &str) -> StopLevel {
        let next = match self.level() {
            StopLevel::None => StopLevel::Finish,
            _ => StopLevel::Now,
        };
        self.request(next, why);
        self.level()
    }

    /// Resolves once a stop of at least `level` has been asked for.
    pub async fn reached(&self, level: StopLevel) {
        loop {
            let notified = self.0.notify.notified();
            if self.level() >= level {
                return;
            }
            notified.await;
        }
    }
}

/// Wires Ctrl-C, SIGTERM and SIGHUP to `stop` on the current tokio runtime.
pub fn on_signals(stop: &StopControl) -> std::io::Result<()> {
    use tokio::signal::unix::{signal, SignalKind};
    let s = stop.clone();
    tokio::spawn(async move {
        while tokio::signal::ctrl_c().await.is_ok() {
            match s.interrupt("Ctrl-C") {
                StopLevel::Finish => eprintln!(
                    "\nCtrl-C: finishing this setpoint, then ramping down and ending the recipe \
                     (Ctrl-C again stops the drive at once)"
                ),
                _ => eprintln!("\nCtrl-C again: stopping the drive now"),
            }
        }
    });
    for (kind, name) in [
        (SignalKind::terminate(), "SIGTERM"),
        (SignalKind::hangup(), "SIGHUP"),
    ] {
        let mut sig = signal(kind)?;
        let s = stop.clone();
        tokio::spawn(async move {
            while sig.recv().await.is_some() {
                eprintln!("\n{name}: stopping the drive now");
                s.request(StopLevel::Now, name);
            }
        });
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_first_interrupt_finishes_the_second_stops_and_nothing_lowers_a_stop() {
        let s = StopControl::new();
        assert_eq!(s.level(), StopLevel::None);
        assert_eq!(s.interrupt("Ctrl-C"), StopLevel::Finish);
        assert_eq!(s.reason(), "Ctrl-C");
        assert_eq!(s.interrupt("Ctrl-C"), StopLevel::Now);
        s.request(StopLevel::Finish, "later");
        assert_eq!(s.level(), StopLevel::Now);
        let t = StopControl::new();
        t.request(StopLevel::Now, "SIGTERM");
        assert_eq!(
            (t.level(), t.reason().as_str()),
            (StopLevel::Now, "SIGTERM")
        );
    }
}
