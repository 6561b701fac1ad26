//! A publisher's own thread behind a bounded queue: the loop never waits
//! on DDS.
//!
//! The loop's side [`Outbox::offer`]s each message and goes on; when the
//! queue is full (the DDS thread is behind) the message is dropped and
//! counted. The thread publishes what it takes; a reader too slow for a
//! reliable topic loses samples (counted, not an error), any other write
//! error is the publisher's failure, kept for the loop's side to report.

use std::sync::atomic::{AtomicU64, Ordering};
use std::sync::{Arc, Mutex};
use std::time::Duration;

use crossbeam::channel::{self, Sender, TrySendError};

/// What a publish did.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum Sent {
    Published,
    /// The DDS layer's window was full (a slow reader): lost, counted.
    Lost,
    /// The publisher cannot go on: why.
    Failed(String),
}

/// Classifies a ros2-client write result.
pub fn sent<D>(r: Result<(), ros2_client::WriteError<D>>) -> Sent {
    match r {
        Ok(()) => Sent::Published,
        Err(ros2_client::WriteError::WouldBlock { .. }) => Sent::Lost,
        Err(e) => Sent::Failed(e.to_string()),
    }
}

/// The loop's end of a publishing thread.
pub struct Outbox<T: Send + 'static> {
    tx: Option<Sender<T>>,
    /// Dropped because the queue was full.
    pub dropped: u64,
    lost: Arc<AtomicU64>,
    published: Arc<AtomicU64>,
    failure: Arc<Mutex<Option<String>>>,
    join: Option<std::thread::JoinHandle<()>>,
}

impl<T: Send + 'static> Outbox<T> {
    /// Starts the thread `name`, which hands each message to `publish`.
    pub fn spawn(
        name: &str,
        capacity: usize,
        mut publish: impl FnMut(T) -> Sent + Send + 'static,
    ) -> std::io::Result<Outbox<T>> {
        let (tx, rx) = channel::bounded::<T>(capacity.max(1));
        let lost = Arc::new(AtomicU64::new(0));
        let published = Arc::new(AtomicU64::new(0));
        let failure = Arc::new(Mutex::new(None));
        let (l, p, f) = (lost.clone(), published.clone(), failure.clone());
        let join = std::thread::Builder::new()
            .name(name.to_string())
            .spawn(move || {
                for m in rx.iter() {
                    match publish(m) {
                        Sent::Published => {
                            p.fetch_add(1, Ordering::Relaxed);
                        }
                        Sent::Lost => {
                            l.fetch_add(1, Ordering::Relaxed);
                        }
                        Sent::Failed(why) => {
                            *f.lock().unwrap_or_else(|e| e.into_inner()) = Some(why);
                            return;
                        }
                    }
                }
            })?;
        Ok(Outbox {
            tx: Some(tx),
            dropped: 0,
            lost,
            published,
            failure,
            join: Some(join),
        })
    }

    /// Queues `m`; false if it was dropped (the queue is full or closed).
    pub fn offer(&mut self, m: T) -> bool {
        let Some(tx) = &self.tx else {
            return false;
        };
        match tx.try_send(m) {
            Ok(()) => true,
            Err(TrySendError::Full(_)) => {
                self.dropped += 1;
                false
            }
            Err(TrySendError::Disconnected(_)) => false,
        }
    }

    /// A second sender into the same queue (for the watchdog's thread).
    pub fn sender(&self) -> Option<Sender<T>> {
        self.tx.clone()
    }

    /// The publisher's failure, if it failed.
    pub fn failure(&self) -> Option<String> {
        self.failure
            .lock()
            .unwrap_or_else(|e| e.into_inner())
            .clone()
    }

    /// Samples lost in DDS (a reader's full window).
    pub fn lost(&self) -> u64 {
        self.lost.load(Ordering::Relaxed)
    }

    /// Samples handed to DDS.
    pub fn published(&self) -> u64 {
        self.published.load(Ordering::Relaxed)
    }

    /// True while the queue holds messages not yet published.
    pub fn pending(&self) -> bool {
        self.tx.as_ref().is_some_and(|t| !t.is_empty())
    }

    /// Waits up to `wait` for the queue to empty.
    pub fn drain(&self, wait: Duration) {
        let start = std::time::Instant::now();
        while self.pending() && self.failure().is_none() && start.elapsed() < wait {
            std::thread::sleep(Duration::from_millis(2));
        }
    }

    /// Closes the queue and waits up to `wait` for the thread.
    pub fn close(&mut self, wait: Duration) {
        self.tx = None;
        if let Some(j) = self.join.take() {
            crate::clock::join_within(j, wait);
        }
    }
}

impl<T: Send + 'static> Drop for Outbox<T> {
    fn drop(&mut self) {
        self.close(Duration::from_secs(1));
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_full_queue_drops_and_counts_and_a_failure_is_kept() {
        let (gate_tx, gate_rx) = channel::bounded::<()>(0);
        let mut out = Outbox::spawn("test-outbox", 2, move |n: u32| {
            let _ = gate_rx.recv();
            if n == 99 {
                Sent::Failed("the writer is gone".into())
            } else {
                Sent::Published
            }
        })
        .unwrap();
        // One taken by the thread (waiting at the gate), two queued.
        let mut accepted = 0;
        for n in 0..10 {
            accepted += u32::from(out.offer(n));
            std::thread::sleep(Duration::from_millis(2));
        }
        assert!((2..=3).contains(&accepted), "{accepted}");
        assert_eq!(out.dropped, 10 - u64::from(accepted));
        for _ in 0..accepted {
            gate_tx.send(()).unwrap();
        }
        // The queue empties before the thread has published its last.
        let start = std::time::Instant::now();
        while out.published() < u64::from(accepted) && start.elapsed() < Duration::from_secs(2) {
            std::thread::sleep(Duration::from_millis(2));
        }
        assert_eq!(out.published(), u64::from(accepted));
        assert!(out.offer(99));
        gate_tx.send(()).unwrap();
        let start = std::time::Instant::now();
        while out.failure().is_none() && start.elapsed() < Duration::from_secs(2) {
            std::thread::sleep(Duration::from_millis(2));
        }
        assert_eq!(out.failure().as_deref(), Some("the writer is gone"));
    }
}
