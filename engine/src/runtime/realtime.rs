//! Real-time scheduling for the loop's thread, where the system allows it.
//!
//! On a loaded machine (a browser and a build beside the show) an ordinary
//! thread waits for a core behind everything else, and the figure misses
//! setpoints. [`request`] asks for what robot controllers ask for
//! (ros2_control's `realtime_tools` does the same): the calling thread, the
//! loop's, under `SCHED_FIFO` at [`LOOP_PRIORITY`], and the process's memory
//! locked (`mlockall`), so no page fault waits for the disk mid-tick. Each
//! part is taken only when it is safe:
//!
//! - `SCHED_FIFO` only while the kernel's real-time throttling is on
//!   (`/proc/sys/kernel/sched_rt_runtime_us` is not -1): a defect that
//!   spins then still leaves the machine 5% of every core. Nothing else of
//!   skyshow runs at that priority; the watchdog runs one above it
//!   (`runtime::watchdog`), and sleeps between its looks.
//! - `mlockall(MCL_CURRENT | MCL_FUTURE)` only with `CAP_IPC_LOCK` or an
//!   unlimited `RLIMIT_MEMLOCK`: past a finite limit, later allocations
//!   would fail.
//!
//! What was granted and what was not, and why, is a [`Realtime`] report the
//! command line prints at start; a system that allows neither runs the loop
//! as an ordinary thread, with a warning. docs/HARDWARE.md says how to allow
//! it (`chrt`, limits.conf, a systemd unit). Only real-time runs ask:
//! in lockstep the loop runs as fast as it can and would hog a core.

/// The loop's `SCHED_FIFO` priority (1-99; ros2_control's default is 50).
pub const LOOP_PRIORITY: i32 = 50;

/// What real-time scheduling the loop got.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Realtime {
    /// The thread's `SCHED_FIFO` priority, or why it has none.
    pub fifo: Result<i32, String>,
    /// Whether the process's memory is locked, or why not.
    pub locked: Result<(), String>,
}

impl Realtime {
    /// One line for the console.
    pub fn describe(&self) -> String {
        match (&self.fifo, &self.locked) {
            (Ok(p), Ok(())) => {
                format!("the loop runs under SCHED_FIFO at priority {p}, its memory locked")
            }
            (Ok(p), Err(why)) => format!(
                "the loop runs under SCHED_FIFO at priority {p}; warning: its memory is not locked ({why})"
            ),
            (Err(why), Ok(())) => format!(
                "warning: the loop runs as an ordinary thread ({why}; docs/HARDWARE.md says how to allow SCHED_FIFO); its memory is locked"
            ),
            (Err(a), Err(b)) => format!(
                "warning: the loop runs as an ordinary thread ({a}) and its memory is not locked ({b}); on a busy machine it may miss ticks (docs/HARDWARE.md says how to allow both)"
            ),
        }
    }

    /// True when neither was granted.
    pub fn is_ordinary(&self) -> bool {
        self.fifo.is_err() && self.locked.is_err()
    }
}

/// Asks for `SCHED_FIFO` for the calling thread and locks the process's
/// memory, each where it is safe (see the module's header).
pub fn request() -> Realtime {
    Realtime {
        fifo: throttling_on().and_then(|()| {
            set_fifo_priority(LOOP_PRIORITY)
                .map(|()| LOOP_PRIORITY)
                .map_err(|e| match e.raw_os_error() {
                    Some(libc::EPERM) => "SCHED_FIFO is not allowed for this user (RLIMIT_RTPRIO is 0, no CAP_SYS_NICE)".to_string(),
                    _ => format!("SCHED_FIFO was refused: {e}"),
                })
        }),
        locked: lock_memory(),
    }
}

/// Puts the calling thread back under the ordinary scheduler (a test's
/// thread after its run).
pub fn release() {
    let param = libc::sched_param { sched_priority: 0 };
    // SAFETY: pthread_self is the calling thread; param is a valid struct.
    unsafe {
        libc::pthread_setschedparam(libc::pthread_self(), libc::SCHED_OTHER, &param);
    }
}

/// The calling thread's `SCHED_FIFO` priority, if it runs under it.
pub fn current_fifo_priority() -> Option<i32> {
    let mut policy = 0;
    let mut param = libc::sched_param { sched_priority: 0 };
    // SAFETY: pthread_self is the calling thread; both out-pointers are valid.
    let r = unsafe { libc::pthread_getschedparam(libc::pthread_self(), &mut policy, &mut param) };
    (r == 0 && policy == libc::SCHED_FIFO).then_some(param.sched_priority)
}

/// Puts the calling thread under `SCHED_FIFO` at `priority`.
pub fn set_fifo_priority(priority: i32) -> std::io::Result<()> {
    let param = libc::sched_param {
        sched_priority: priority.clamp(1, 99),
    };
    // SAFETY: pthread_self is the calling thread; param is a valid struct.
    let r = unsafe { libc::pthread_setschedparam(libc::pthread_self(), libc::SCHED_FIFO, &param) };
    if r == 0 {
        Ok(())
    } else {
        Err(std::io::Error::from_raw_os_error(r))
    }
}

/// Ok while the kernel's real-time throttling is on.
fn throttling_on() -> Result<(), String> {
    match std::fs::read_to_string("/proc/sys/kernel/sched_rt_runtime_us") {
        Ok(t) if t.trim() == "-1" => Err(
            "the kernel's real-time throttling is off (kernel.sched_rt_runtime_us = -1), and a real-time thread could then starve the machine"
                .to_string(),
        ),
        _ => Ok(()),
    }
}

/// Locks the process's memory where no later allocation can fail for it.
fn lock_memory() -> Result<(), String> {
    let mut limit = libc::rlimit {
        rlim_cur: 0,
        rlim_max: 0,
    };
    // SAFETY: a valid out-pointer.
    let r = unsafe { libc::getrlimit(libc::RLIMIT_MEMLOCK, &mut limit) };
    let unlimited = r == 0 && limit.rlim_cur == libc::RLIM_INFINITY;
    if !unlimited && !has_capability(CAP_IPC_LOCK) {
        return Err(format!(
            "RLIMIT_MEMLOCK is {} KiB (ulimit -l) and skyshow needs more: locking would make later allocations fail",
            limit.rlim_cur / 1024
        ));
    }
    // SAFETY: mlockall takes flags only.
    let r = unsafe { libc::mlockall(libc::MCL_CURRENT | libc::MCL_FUTURE) };
    if r == 0 {
        Ok(())
    } else {
        Err(format!("mlockall: {}", std::io::Error::last_os_error()))
    }
}

/// Linux's capability number for locking memory.
const CAP_IPC_LOCK: u32 = 14;

/// Whether the process has capability `cap` in force (from
/// `/proc/self/status`).
fn has_capability(cap: u32) -> bool {
    let Ok(status) = std::fs::read_to_string("/proc/self/status") else {
        return false;
    };
    status
        .lines()
        .find_map(|l| l.strip_prefix("CapEff:"))
        .and_then(|hex| u64::from_str_radix(hex.trim(), 16).ok())
        .is_some_and(|bits| bits & (1 << cap) != 0)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_report_says_what_was_granted() {
        let r = Realtime {
            fifo: Ok(50),
            locked: Err("RLIMIT_MEMLOCK is 8192 KiB".into()),
        };
        assert!(r.describe().contains("SCHED_FIFO at priority 50"));
        assert!(r.describe().contains("not locked (RLIMIT_MEMLOCK"));
        let r = Realtime {
            fifo: Err("no".into()),
            locked: Err("no".into()),
        };
        assert!(r.is_ordinary() && r.describe().starts_with("warning:"));
    }

    #[test]
    fn a_thread_that_asked_can_go_back() {
        // Granted or not (it depends on the machine), asking never fails
        // and the thread can always return to the ordinary scheduler.
        let got = std::thread::spawn(|| {
            let r = set_fifo_priority(LOOP_PRIORITY);
            let during = current_fifo_priority();
            release();
            (r.is_ok(), during, current_fifo_priority())
        })
        .join()
        .unwrap();
        assert_eq!(got.1.is_some(), got.0);
        assert_eq!(got.2, None);
    }
}
