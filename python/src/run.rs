//! Every computation runs on a worker thread while the calling thread
//! waits with the GIL released, so other Python threads run meanwhile;
//! the waiting thread looks at Python's signals every [`POLL`], so Ctrl-C
//! raises `KeyboardInterrupt` at once. The interrupted work cannot be
//! stopped half-way (the diagnostics have no cancellation points): it
//! finishes on its thread and its result is dropped.

use std::sync::mpsc;
use std::time::Duration;

use discdiag_analysis::Snapshot;
use discdiag_analysis::global::Diagnostic;
use pyo3::exceptions::PyRuntimeError;
use pyo3::prelude::*;

use crate::output::{Frame, emit};
use crate::snapshot::Input;

/// How often the waiting thread looks for signals.
const POLL: Duration = Duration::from_millis(50);

/// Runs `f` on a worker thread and returns its result, raising
/// `KeyboardInterrupt` (or whatever a signal handler raises) if a signal
/// arrives first.
pub fn compute<T, F>(py: Python<'_>, f: F) -> PyResult<T>
where
    T: Send + 'static,
    F: FnOnce() -> PyResult<T> + Send + 'static,
{
    let (tx, mut rx) = mpsc::sync_channel(1);
    std::thread::Builder::new()
        .name("discdiag".into())
        .spawn(move || {
            // The receiver is gone only after an interruption.
            let _ = tx.send(f());
        })
        .map_err(|e| PyRuntimeError::new_err(format!("cannot start a worker thread: {e}")))?;
    loop {
        // The receiver moves to the detached closure and back (it is Send,
        // not Sync).
        let (got, back) = py.detach(move || (rx.recv_timeout(POLL), rx));
        rx = back;
        match got {
            Ok(result) => return result,
            Err(mpsc::RecvTimeoutError::Timeout) => py.check_signals()?,
            Err(mpsc::RecvTimeoutError::Disconnected) => {
                return Err(PyRuntimeError::new_err(
                    "the computation panicked (its message is on stderr)",
                ));
            }
        }
    }
}

/// Runs the diagnostic `f` of one snapshot `input` (a file read with
/// `columns` besides `x y z m h`, `None` for all it holds) as [`compute`]
/// does, and returns its result in the form `frame` asks for; an error
/// names the file, as on the command line.
pub fn diagnose<'py, D, F>(
    py: Python<'py>,
    input: Input,
    columns: Option<&'static [&'static str]>,
    frame: Frame,
    f: F,
) -> PyResult<Bound<'py, PyAny>>
where
    D: Diagnostic + Send + 'static,
    F: FnOnce(&Snapshot) -> discdiag_analysis::Result<D> + Send + 'static,
{
    let d = compute(py, move || {
        let snap = input.load(columns)?;
        f(&snap).map_err(|e| input.fail(e))
    })?;
    emit(py, &d, frame)
}
