//! The one WaitSet loop every process waits in: services through [`crate::service`], tools that
//! follow a robot (the recorder, the monitor, the launcher) directly. A wake-up is handed what woke
//! it and says how long the next wait may last.

use std::ops::ControlFlow;
use std::time::Duration;

use iceoryx2::prelude::CallbackProgression;
use iceoryx2::waitset::{WaitSet, WaitSetAttachmentId, WaitSetGuard, WaitSetRunResult};

use crate::channel::Ipc;

/// Catches SIGINT and SIGTERM from now on. iceoryx2 installs its handler at a process's first
/// wait; until then a stop signal kills with the default action, so a service stopped while it
/// starts (loading its state, opening ports) would die by the signal instead of ending its loop.
/// Caught, the first wait returns "termination requested" and the process stops cleanly.
pub fn catch_stop_signals() {
    let _ = iceoryx2_bb_posix::signal::SignalHandler::termination_requested();
}

/// Whether SIGINT or SIGTERM came since [`catch_stop_signals`] (for tools that wait in loops of
/// their own).
pub fn stop_requested() -> bool {
    iceoryx2_bb_posix::signal::SignalHandler::termination_requested()
}

/// What woke a process in [`serve_until`]: the attachments that had something to say. None when
/// the deadline passed, when a signal that does not stop the process cut the wait short, and on
/// the first call, before any wait.
#[derive(Debug)]
pub struct Attachments<'a, S: iceoryx2::service::Service>(&'a [WaitSetAttachmentId<S>]);

impl<S: iceoryx2::service::Service> Attachments<'_, S> {
    /// Whether `guard`'s attachment (a notification or an interval) is among them.
    pub fn by(&self, guard: &WaitSetGuard<S>) -> bool {
        self.0.iter().any(|id| id.has_event_from(guard))
    }
}

/// The one wait loop. `wake` is called once before the first wait and then after every wake-up,
/// with what woke it; it does the process's work and says how long the next wait may last at
/// most (`Continue(Duration::MAX)`: no deadline, only events) or that the process is done
/// (`Break`). Ends with `Ok` at a termination request (SIGTERM, SIGINT) or a `Break`, with the
/// first error otherwise. A wait some other signal cut short (the process stopped and continued,
/// a debugger attached) is a wake-up with nothing: only a stop signal ends a process.
pub fn serve_until<S: iceoryx2::service::Service>(
    waitset: &WaitSet<S>,
    mut wake: impl FnMut(Attachments<'_, S>) -> anyhow::Result<ControlFlow<(), Duration>>,
) -> anyhow::Result<()> {
    let mut ids: Vec<WaitSetAttachmentId<S>> = Vec::new();
    let mut timeout = match wake(Attachments(&ids))? {
        ControlFlow::Continue(t) => t,
        ControlFlow::Break(()) => return Ok(()),
    };
    loop {
        ids.clear();
        let result = waitset.wait_and_process_once_with_timeout(
            |id| {
                ids.push(id);
                CallbackProgression::Continue
            },
            timeout,
        );
        match result {
            Ok(WaitSetRunResult::TerminationRequest) => return Ok(()),
            Ok(_) => {}
            Err(e) => anyhow::bail!("WaitSet: {e:?}"),
        }
        timeout = match wake(Attachments(&ids))? {
            ControlFlow::Continue(t) => t,
            ControlFlow::Break(()) => return Ok(()),
        };
    }
}

/// Keeps `listener` attached to `waitset` exactly while `wanted`, in `guard`: for a channel whose
/// messages matter only while the process waits on its sender. While detached, a notification
/// that comes stays pending in the listener, and its sender sends no second one until it is
/// taken, so the first wake-up after attaching takes what came meanwhile; and no wake-up is spent
/// on what nothing waits for.
pub fn attach_while<'w>(
    waitset: &'w WaitSet<Ipc>,
    listener: &'w iceoryx2::port::listener::Listener<Ipc>,
    wanted: bool,
    guard: &mut Option<WaitSetGuard<'w, 'w, Ipc>>,
) -> anyhow::Result<()> {
    match (wanted, guard.is_some()) {
        (true, false) => {
            *guard = Some(
                waitset
                    .attach_notification(listener)
                    .map_err(|e| anyhow::anyhow!("attaching a listener: {e:?}"))?,
            )
        }
        (false, true) => *guard = None,
        _ => {}
    }
    Ok(())
}
