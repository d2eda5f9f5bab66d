//! Long work without the GIL, interruptible by Ctrl-C.
//!
//! The work runs on a scoped thread while the calling thread, detached from the interpreter,
//! waits for it and every [`POLL`] attaches to run Python's signal handlers
//! (`PyErr_CheckSignals`). A KeyboardInterrupt (Ctrl-C in a terminal, "interrupt the
//! kernel" in a notebook) sets the flag the work watches (the engine's interrupt flag, the
//! sweep's, the `interrupt` option of compare, diagnose and fit); the work then ends at its
//! next step (a replay, for the campaign workflows) and finalizes what it writes, and the
//! caller re-raises the KeyboardInterrupt.

use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::mpsc;
use std::time::Duration;

use pyo3::prelude::*;

/// How often the waiting thread looks at Python's signals.
pub const POLL: Duration = Duration::from_millis(25);

/// Runs `work` on a thread of its own without the GIL; returns its result and the
/// KeyboardInterrupt (or other signal handler error) raised meanwhile, if any, after which
/// `flag` was set.
pub fn run<T: Send>(
    py: Python<'_>,
    flag: &Arc<AtomicBool>,
    work: impl FnOnce() -> T + Send,
) -> PyResult<(T, Option<PyErr>)> {
    let out = py.detach(|| {
        std::thread::scope(|scope| {
            let (tx, rx) = mpsc::channel::<()>();
            let handle = std::thread::Builder::new()
                .name("flutterlab".into())
                .spawn_scoped(scope, move || {
                    let r = work();
                    let _ = tx.send(());
                    r
                })
                .map_err(|e| format!("cannot start the simulation thread: {e}"))?;
            let mut signal: Option<PyErr> = None;
            loop {
                match rx.recv_timeout(POLL) {
                    Ok(()) | Err(mpsc::RecvTimeoutError::Disconnected) => break,
                    Err(mpsc::RecvTimeoutError::Timeout) => {
                        if signal.is_none()
                            && let Err(e) = Python::attach(|py| py.check_signals())
                        {
                            flag.store(true, Ordering::SeqCst);
                            signal = Some(e);
                        }
                    }
                }
            }
            match handle.join() {
                Ok(r) => Ok((r, signal)),
                Err(p) => Err(format!("internal error (panic): {}", panic_text(&p))),
            }
        })
    });
    out.map_err(pyo3::exceptions::PyRuntimeError::new_err)
}

fn panic_text(p: &Box<dyn std::any::Any + Send>) -> String {
    p.downcast_ref::<&str>()
        .map(|s| s.to_string())
        .or_else(|| p.downcast_ref::<String>().cloned())
        .unwrap_or_else(|| "unknown".into())
}
