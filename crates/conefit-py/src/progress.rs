//! A Python callable as the library's [`conefit::Progress`]: called as `callback(stage, done, total)` (the
//! stage's name, steps done, steps in all or 0 when not known) when a stage begins and ends and, in between, at
//! most every tenth of a second. The library calls from its worker threads while the GIL is released; each call
//! takes the GIL for the callback alone. An exception raised by the callback does not stop the fit (the
//! library cannot be interrupted midway): the first one is raised when the fit returns.

use pyo3::prelude::*;
use std::sync::Mutex;
use std::time::{Duration, Instant};

/// The least time between two calls within a stage.
const EVERY: Duration = Duration::from_millis(100);

struct State {
    stage: String,
    done: u64,
    total: u64,
    last: Option<Instant>,
}

/// The callback and what it has been told.
pub struct PyProgress {
    callback: Py<PyAny>,
    state: Mutex<State>,
    error: Mutex<Option<PyErr>>,
}

impl PyProgress {
    /// Reports to `callback`.
    pub fn new(callback: Py<PyAny>) -> Self {
        PyProgress {
            callback,
            state: Mutex::new(State {
                stage: String::new(),
                done: 0,
                total: 0,
                last: None,
            }),
            error: Mutex::new(None),
        }
    }

    /// The first exception the callback raised, if any.
    pub fn take_error(&self) -> Option<PyErr> {
        self.error.lock().map_or(None, |mut e| e.take())
    }

    fn call(&self, stage: String, done: u64, total: u64) {
        Python::attach(|py| {
            if let Err(e) = self.callback.call1(py, (stage, done, total)) {
                if let Ok(mut slot) = self.error.lock() {
                    slot.get_or_insert(e);
                }
            }
        });
    }

    /// Calls the callback with the state after `update`, when `force` or enough time has passed.
    fn report(&self, force: bool, update: impl FnOnce(&mut State)) {
        let call = {
            let Ok(mut s) = self.state.lock() else { return };
            update(&mut s);
            let due = force || s.last.is_none_or(|t| t.elapsed() >= EVERY);
            if due {
                s.last = Some(Instant::now());
            }
            due.then(|| (s.stage.clone(), s.done, s.total))
        };
        if let Some((stage, done, total)) = call {
            self.call(stage, done, total);
        }
    }
}

impl conefit::Progress for PyProgress {
    fn stage(&self, name: &str, total: u64) {
        self.report(true, |s| {
            s.stage = name.to_string();
            s.done = 0;
            s.total = total;
        });
    }

    fn step(&self, n: u64) {
        self.report(false, |s| s.done += n);
    }

    fn done(&self) {
        self.report(true, |s| s.done = s.total.max(s.done));
    }
}
