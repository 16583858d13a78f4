//! Where a model's Rust work runs, and how Python waits for it.
//!
//! drl's agents and runs are not `Send` (an agent is a `Box<dyn Agent>`),
//! so a model cannot hand its agent from one thread to another. Instead
//! each model owns a [`Worker`]: a compute pool of its own, one of whose
//! threads holds the model's state for the model's whole life and runs
//! every job sent to it, in order. Training therefore runs on a thread of
//! the compute pool, as `drl train` does (the autograd's side-by-side
//! products hand their second half to the pool's other threads), and the
//! Python thread that asked waits with the GIL released.
//!
//! Waiting for a training job, the Python thread wakes every
//! [`POLL`] to let Python's signal handlers run
//! ([`Pending::wait_interruptibly`]): Ctrl-C (SIGINT's `KeyboardInterrupt`,
//! or whatever exception a handler raises) asks the run to stop after its
//! current step, the run writes its final checkpoint, and then the
//! exception is raised. No handler of drl's replaces Python's, so Ctrl-C
//! outside `learn` behaves as Python's always does. The caller always
//! waits for the run to end (a second Ctrl-C does not cut that short: the
//! run stops within one step, or the 2 s an update under way may take), so
//! that no thread of drl's calls into Python after its caller has gone on,
//! perhaps to exit.

use drl::run::StopRequest;
use pyo3::exceptions::PyRuntimeError;
use pyo3::prelude::*;
use std::panic::{catch_unwind, AssertUnwindSafe};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::mpsc::{self, Receiver, RecvTimeoutError, Sender};
use std::sync::{Arc, OnceLock};
use std::thread::ThreadId;
use std::time::Duration;

/// How often a Python thread waiting for training lets signal handlers run.
pub const POLL: Duration = Duration::from_millis(50);

/// A job for the worker's state.
type Job<S> = Box<dyn FnOnce(&mut S) + Send>;

/// A thread of a compute pool of its own that holds a state `S` and runs
/// jobs on it, one at a time, in the order they were sent.
pub struct Worker<S> {
    // Dropped first: the job loop ends, then the pool's threads.
    jobs: Sender<Job<S>>,
    thread: Arc<OnceLock<ThreadId>>,
    broken: Arc<AtomicBool>,
    _pool: rayon::ThreadPool,
}

impl<S: Default + 'static> Worker<S> {
    /// A worker on a pool of `threads` threads (all of this machine's
    /// cores when `None`), its state `S::default()`.
    pub fn start(threads: Option<usize>) -> PyResult<Worker<S>> {
        let threads = threads.unwrap_or_else(|| {
            std::thread::available_parallelism().map_or(1, std::num::NonZeroUsize::get)
        });
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .thread_name(|i| format!("drl-model-{i}"))
            .build()
            .map_err(|e| PyRuntimeError::new_err(format!("cannot start {threads} threads: {e}")))?;
        let (jobs, queue): (Sender<Job<S>>, Receiver<Job<S>>) = mpsc::channel();
        let thread = Arc::new(OnceLock::new());
        let id = Arc::clone(&thread);
        pool.spawn(move || {
            let _ = id.set(std::thread::current().id());
            let mut state = S::default();
            // Ends when the worker (its sender) is dropped.
            while let Some(job) = receive(&queue) {
                job(&mut state);
            }
        });
        Ok(Worker {
            jobs,
            thread,
            broken: Arc::new(AtomicBool::new(false)),
            _pool: pool,
        })
    }

    /// Sends `job` to the worker; its result comes back through the
    /// [`Pending`]. Refused from the worker's own thread (a Python callback
    /// running inside training, which would wait for itself), and after a
    /// job panicked (the state may be half changed).
    pub fn send<R: Send + 'static>(
        &self,
        job: impl FnOnce(&mut S) -> R + Send + 'static,
    ) -> PyResult<Pending<R>> {
        if self.thread.get() == Some(&std::thread::current().id()) {
            return Err(PyRuntimeError::new_err(
                "a model cannot be used from inside one of its callbacks while it learns \
                 (only its num_timesteps and logger); EvalCallback and CheckpointCallback \
                 save models during training",
            ));
        }
        if self.broken.load(Ordering::SeqCst) {
            return Err(PyRuntimeError::new_err(
                "this model is unusable: an earlier call panicked inside drl (a bug; please report it)",
            ));
        }
        let (reply, result) = mpsc::channel();
        let broken = Arc::clone(&self.broken);
        let job: Job<S> = Box::new(move |state: &mut S| {
            let outcome = catch_unwind(AssertUnwindSafe(|| job(state))).map_err(|panic| {
                broken.store(true, Ordering::SeqCst);
                panic_message(panic.as_ref())
            });
            let _ = reply.send(outcome);
        });
        self.jobs
            .send(job)
            .map_err(|_| PyRuntimeError::new_err("the model's worker thread has ended"))?;
        Ok(Pending { result })
    }
}

/// How long a thread waiting for a short job's answer, or a worker for its
/// next job, polls before it sleeps: a `predict` in a loop (an evaluation,
/// a user's env loop) then costs no thread wake-ups.
const SPIN: Duration = Duration::from_micros(100);

/// The next message, polled for [`SPIN`] before sleeping on it; `None`
/// once every sender is gone.
fn receive<T>(queue: &Receiver<T>) -> Option<T> {
    let started = std::time::Instant::now();
    loop {
        match queue.try_recv() {
            Ok(message) => return Some(message),
            Err(mpsc::TryRecvError::Disconnected) => return None,
            Err(mpsc::TryRecvError::Empty) if started.elapsed() < SPIN => {
                std::hint::spin_loop();
            }
            Err(mpsc::TryRecvError::Empty) => return queue.recv().ok(),
        }
    }
}

/// What a panic carried, as text.
fn panic_message(panic: &(dyn std::any::Any + Send)) -> String {
    panic
        .downcast_ref::<&str>()
        .map(|s| s.to_string())
        .or_else(|| panic.downcast_ref::<String>().cloned())
        .unwrap_or_else(|| "a panic without a message".to_string())
}

/// A job's result, to come.
pub struct Pending<R> {
    result: Receiver<Result<R, String>>,
}

fn ended(message: String) -> PyErr {
    PyRuntimeError::new_err(format!("drl panicked: {message}"))
}

impl<R: Send> Pending<R> {
    /// Waits for the result with the GIL released.
    pub fn wait(self, py: Python<'_>) -> PyResult<R> {
        let result = self.result;
        match py.detach(move || receive(&result)) {
            Some(outcome) => outcome.map_err(ended),
            None => Err(PyRuntimeError::new_err(
                "the model's worker thread ended before answering",
            )),
        }
    }

    /// Waits for the result with the GIL released, letting Python's signal
    /// handlers run every [`POLL`]. The first exception a handler raises
    /// (Ctrl-C's `KeyboardInterrupt`) asks `stop`, and is returned beside
    /// the result once the job ends.
    pub fn wait_interruptibly(
        self,
        py: Python<'_>,
        stop: &StopRequest,
    ) -> PyResult<(R, Option<PyErr>)> {
        let mut result = self.result;
        let mut interrupted: Option<PyErr> = None;
        loop {
            let (got, back) = py.detach(move || (result.recv_timeout(POLL), result));
            result = back;
            match got {
                Ok(outcome) => return Ok((outcome.map_err(ended)?, interrupted)),
                Err(RecvTimeoutError::Timeout) => {
                    // A later press while the run stops (within a step, or
                    // the 2 s an update under way may take) is not raised:
                    // the first one is, once the run has stopped.
                    if let Err(raised) = py.check_signals() {
                        stop.stop();
                        interrupted.get_or_insert(raised);
                    }
                }
                Err(RecvTimeoutError::Disconnected) => {
                    return Err(PyRuntimeError::new_err(
                        "the model's worker thread ended before answering",
                    ))
                }
            }
        }
    }
}

/// The Python thread state of a thread that Python did not start, kept
/// while the guard lives, the GIL released.
///
/// Without it every `Python::attach` on such a thread (a callback's step,
/// a Python env's step) makes a thread state and destroys it again on
/// release; with it an attach only takes the GIL. A `learn` keeps one on
/// its training thread for the whole run, and releases it before its
/// caller (waiting for it) is answered, so the thread never touches
/// Python while the interpreter may be finalizing.
pub struct ThreadState {
    kept: Option<(pyo3::ffi::PyGILState_STATE, *mut pyo3::ffi::PyThreadState)>,
}

impl ThreadState {
    /// Keeps this thread's Python thread state (makes one if it has none).
    pub fn keep() -> ThreadState {
        // SAFETY: `Py_IsInitialized` may be called at any time. Then
        // `PyGILState_Ensure` takes the GIL with this thread's state (made
        // if needed), and `PyEval_SaveThread` releases the GIL, leaving the
        // state bound to the thread with its count at one; `drop` undoes
        // both in reverse order on the same thread (the guard is neither
        // `Send` nor `Sync`: it holds a raw pointer).
        let kept = unsafe {
            (pyo3::ffi::Py_IsInitialized() != 0).then(|| {
                let gstate = pyo3::ffi::PyGILState_Ensure();
                (gstate, pyo3::ffi::PyEval_SaveThread())
            })
        };
        ThreadState { kept }
    }
}

impl Drop for ThreadState {
    fn drop(&mut self) {
        if let Some((gstate, tstate)) = self.kept.take() {
            // SAFETY: the matching calls of `keep`, on the same thread,
            // with the GIL not held by this thread (every attach since has
            // been released).
            unsafe {
                pyo3::ffi::PyEval_RestoreThread(tstate);
                pyo3::ffi::PyGILState_Release(gstate);
            }
        }
    }
}

/// Runs `work` on a thread of `pool` (rayon's global pool when `None`) and
/// waits for it as [`Pending::wait_interruptibly`] does: `drl.train`'s
/// run, which keeps no state between calls.
pub fn run_interruptibly<R: Send + 'static>(
    py: Python<'_>,
    pool: Option<rayon::ThreadPool>,
    stop: &StopRequest,
    work: impl FnOnce() -> R + Send + 'static,
) -> PyResult<(R, Option<PyErr>)> {
    let (reply, result) = mpsc::channel();
    let job = move || {
        let python = ThreadState::keep();
        let outcome =
            catch_unwind(AssertUnwindSafe(work)).map_err(|panic| panic_message(panic.as_ref()));
        drop(python);
        let _ = reply.send(outcome);
    };
    match pool {
        // The job keeps its pool alive, also after a second Ctrl-C has
        // stopped the waiting.
        Some(pool) => {
            let pool = Arc::new(pool);
            let keep = Arc::clone(&pool);
            pool.spawn(move || {
                let _pool = keep;
                job();
            });
        }
        None => rayon::spawn(job),
    }
    Pending { result }.wait_interruptibly(py, stop)
}
