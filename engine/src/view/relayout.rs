//! The view's layout thread: lays out the graph of a reloaded show (dot
//! may take up to its time limit) so the loop's thread never does.
//!
//! The loop puts the newest unlaid [`ShowInfo`] in a one-place tray (a
//! newer one replaces one not yet taken: only the last reload's graph is
//! worth drawing) and nudges the thread; the thread takes it, lays it out
//! and hands it to the hub like any other update (with a deadline: a hub
//! that has stopped is not waited for). Dropping the [`Relayout`] ends the
//! thread once its current layout is done.

use std::sync::{Arc, Mutex};
use std::time::Duration;

use crossbeam::channel::{Sender, bounded};

use super::{ShowInfo, Update};

/// How long the thread waits for room in the hub's queue.
const HAND_OVER: Duration = Duration::from_secs(1);

/// The loop's end of the layout thread.
pub(super) struct Relayout {
    tray: Arc<Mutex<Option<Box<ShowInfo>>>>,
    nudge: Sender<()>,
}

impl Relayout {
    /// Starts the thread, which hands what it lays out to `hub`.
    pub(super) fn start(hub: Sender<Update>) -> std::io::Result<Relayout> {
        let tray: Arc<Mutex<Option<Box<ShowInfo>>>> = Arc::new(Mutex::new(None));
        let (nudge, woken) = bounded::<()>(1);
        let t = tray.clone();
        std::thread::Builder::new()
            .name("skyshow-view-layout".into())
            .spawn(move || {
                while woken.recv().is_ok() {
                    let next = t.lock().unwrap_or_else(|e| e.into_inner()).take();
                    if let Some(mut info) = next {
                        info.lay_out();
                        let _ = hub.send_timeout(Update::Info(info), HAND_OVER);
                    }
                }
            })?;
        Ok(Relayout { tray, nudge })
    }

    /// Lays `info`'s graph out on the thread, replacing one still waiting.
    /// Returns at once: the tray's lock is only ever held to swap a box.
    pub(super) fn lay_out(&self, info: ShowInfo) {
        *self.tray.lock().unwrap_or_else(|e| e.into_inner()) = Some(Box::new(info));
        let _ = self.nudge.try_send(());
    }
}
