//! The console of a running show: lines printed from the control loop go
//! through a thread of their own, so a terminal that stops reading (Ctrl-S,
//! a paused pager, a stalled ssh link, a full pipe) never holds up a tick.
//!
//! [`Terminal::line`] queues a line; when the queue is full the line is
//! dropped and counted, and the count is printed once the queue has room
//! again. [`Terminal::finish`] waits (a bounded time) for the queue to drain.

use std::io::Write;
use std::thread::JoinHandle;
use std::time::{Duration, Instant};

use crossbeam::channel::{Receiver, Sender, TrySendError, bounded};

/// Lines the console may fall behind by.
const QUEUE_LINES: usize = 1000;

pub struct Terminal {
    tx: Option<Sender<String>>,
    dropped: usize,
    join: Option<JoinHandle<()>>,
}

impl Terminal {
    /// A console printing to stdout.
    pub fn stdout() -> Terminal {
        let (tx, rx) = bounded::<String>(QUEUE_LINES);
        let join = std::thread::Builder::new()
            .name("console".into())
            .spawn(move || print_lines(&rx))
            .ok();
        Terminal {
            tx: Some(tx),
            dropped: 0,
            join,
        }
    }

    /// A console that prints nothing (one that has been finished).
    pub fn closed() -> Terminal {
        Terminal {
            tx: None,
            dropped: 0,
            join: None,
        }
    }

    /// Queues `text` (a line without its line break); never waits.
    pub fn line(&mut self, text: String) {
        let Some(tx) = &self.tx else { return };
        if self.dropped > 0 {
            let note = format!(
                "(console: {} lines dropped: the terminal was not reading)",
                self.dropped
            );
            if tx.try_send(note).is_ok() {
                self.dropped = 0;
            }
        }
        match tx.try_send(text) {
            Ok(()) => {}
            Err(TrySendError::Full(_)) => self.dropped += 1,
            Err(TrySendError::Disconnected(_)) => self.tx = None,
        }
    }

    /// Queues `text`, waiting up to `limit` for room (the last lines of a
    /// run: its summary should not be the line that is dropped).
    pub fn last_line(&mut self, text: String, limit: Duration) {
        let Some(tx) = &self.tx else { return };
        if self.dropped > 0 {
            let note = format!(
                "(console: {} lines dropped: the terminal was not reading)",
                self.dropped
            );
            if tx.send_timeout(note, limit).is_ok() {
                self.dropped = 0;
            }
        }
        let _ = tx.send_timeout(text, limit);
    }

    /// Lets the queue drain, for at most `limit`.
    pub fn finish(mut self, limit: Duration) {
        drop(self.tx.take());
        if let Some(join) = self.join.take() {
            let deadline = Instant::now() + limit;
            while !join.is_finished() && Instant::now() < deadline {
                std::thread::sleep(Duration::from_millis(5));
            }
            if join.is_finished() {
                let _ = join.join();
            }
        }
    }
}

fn print_lines(rx: &Receiver<String>) {
    let stdout = std::io::stdout();
    for line in rx {
        let mut out = stdout.lock();
        super::note_write(writeln!(out, "{line}"));
        // Print what is queued in one go, then flush.
        while let Ok(more) = rx.try_recv() {
            super::note_write(writeln!(out, "{more}"));
        }
        super::note_write(out.flush());
    }
}
