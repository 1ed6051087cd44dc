//! How a long core call, running without the GIL, looks at Python between its steps: a
//! pending signal (Ctrl-C) or an exception of the caller's progress callback stops the
//! call, and that exception is raised once the call has returned.

use crate::convert::type_name;
use crate::errors::argument_type;
use pyo3::call::PyCallArgs;
use pyo3::prelude::*;
use std::ops::ControlFlow;

/// The progress callback of one core call, and the exception that stopped it.
pub(crate) struct Watch<'a> {
    callback: Option<&'a Py<PyAny>>,
    stopped_by: Option<PyErr>,
}

impl<'a> Watch<'a> {
    /// A watch that calls `callback` (if any) at every look; an `ArgumentTypeError`
    /// naming `argument` if it cannot be called.
    pub(crate) fn new(
        py: Python<'_>,
        callback: Option<&'a Py<PyAny>>,
        argument: &str,
    ) -> PyResult<Self> {
        if let Some(cb) = callback
            && !cb.bind(py).is_callable()
        {
            return Err(argument_type(format!(
                "{argument}: expected a callable or None, got {}",
                type_name(cb.bind(py))
            )));
        }
        Ok(Self {
            callback,
            stopped_by: None,
        })
    }

    /// Takes the GIL, checks for a pending signal and calls the callback with `args`;
    /// [`ControlFlow::Break`] (and the exception kept) if either raised.
    pub(crate) fn look<A>(&mut self, args: A) -> ControlFlow<()>
    where
        A: for<'py> PyCallArgs<'py>,
    {
        let outcome = Python::attach(|py| {
            py.check_signals()?;
            if let Some(cb) = self.callback {
                cb.call1(py, args)?;
            }
            Ok::<(), PyErr>(())
        });
        match outcome {
            Ok(()) => ControlFlow::Continue(()),
            Err(e) => {
                self.stopped_by = Some(e);
                ControlFlow::Break(())
            }
        }
    }

    /// `Err` with the exception that stopped the call, if one did.
    pub(crate) fn finish(self) -> PyResult<()> {
        self.stopped_by.map_or(Ok(()), Err)
    }
}
